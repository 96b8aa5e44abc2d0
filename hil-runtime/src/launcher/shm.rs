//! The instance's shared memory: refused if a role this run starts is already live, leftovers
//! of crashed runs removed before the start, the instance's files removed at the end unless
//! an external peer still holds them.

use super::options::RunOptions;
use std::time::{Duration, Instant};
use wire_contract::instance::Leftovers;
use wire_contract::ports::{self, NODE_LAUNCHER};

/// Every role a node of an instance can have.
const ALL_ROLES: [&str; 4] = [
    ports::NODE_PLANT,
    ports::NODE_CONTROLLER,
    ports::NODE_MONITOR,
    NODE_LAUNCHER,
];

/// Makes the instance ready for a run. Leftovers of an earlier crash of the same instance
/// name never prevent a start, and those of other crashed instances (no live node, files
/// older than a minute) go too. A live node of a role this run starts means the instance is
/// in use; an external peer that is already up keeps its shared memory.
pub(super) fn prepare(instance: &str, opts: &RunOptions) -> anyhow::Result<()> {
    let live = live_roles(instance, &ALL_ROLES);
    let external = external_roles(opts);
    let in_use = in_use(&live, &external);
    anyhow::ensure!(
        in_use.is_empty(),
        "instance {instance} is in use: a live {} node runs on it (another run?); choose another --instance",
        in_use.join(" and ")
    );
    if live.is_empty() {
        let _ = wire_contract::instance::remove_leftovers(instance);
    } else {
        println!(
            "the external {} is already up on {instance}: its shared memory is kept",
            live.join(" and ")
        );
    }
    let stale = wire_contract::instance::remove_stale_instances(Duration::from_secs(60), instance);
    if !stale.is_empty() {
        println!(
            "removed the shared memory of {} crashed earlier instance(s)",
            stale.len()
        );
    }
    Ok(())
}

/// Removes the instance's shared memory at the end of the run. An external peer
/// (`--no-plant`, `--no-controller`) may still hold its node: its shared memory is not ours
/// to remove while it lives. Gives it `grace` to end, then leaves it.
pub(super) fn release(instance: &str, opts: &RunOptions, grace: Duration) -> anyhow::Result<Leftovers> {
    let external = external_peers_alive(instance, opts, grace);
    if external.is_empty() {
        return Ok(wire_contract::instance::remove_leftovers(instance)?);
    }
    println!(
        "the external {} still runs: its shared memory is left to it (removed by the next run of this instance)",
        external.join(" and ")
    );
    Ok(Leftovers::default())
}

/// The live roles that are not external: the ones this run would start again.
fn in_use<'a>(live: &[&'a str], external: &[&str]) -> Vec<&'a str> {
    live.iter().copied().filter(|r| !external.contains(r)).collect()
}

/// The roles the launcher does not start (`--no-plant`, `--no-controller`).
fn external_roles(opts: &RunOptions) -> Vec<&'static str> {
    [
        (opts.no_plant, ports::NODE_PLANT),
        (opts.no_controller, ports::NODE_CONTROLLER),
    ]
    .into_iter()
    .filter_map(|(external, name)| external.then_some(name))
    .collect()
}

/// Which of `roles` have a live node in the instance (none if the instance has no iceoryx2
/// files yet).
fn live_roles(instance: &str, roles: &[&'static str]) -> Vec<&'static str> {
    let Ok(config) = wire_contract::instance::iceoryx_config(instance) else {
        return Vec::new();
    };
    roles
        .iter()
        .copied()
        .filter(|name| matches!(ports::peer_status(&config, name), Ok(ports::PeerStatus::Alive)))
        .collect()
}

/// The external peers whose node is still alive after waiting up to `grace` for them to end.
fn external_peers_alive(instance: &str, opts: &RunOptions, grace: Duration) -> Vec<&'static str> {
    let roles = external_roles(opts);
    let until = Instant::now() + grace;
    loop {
        let alive = live_roles(instance, &roles);
        if alive.is_empty() || Instant::now() >= until {
            return alive;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::launcher::options::tests::options;

    #[test]
    fn the_external_roles_are_those_not_started() {
        let mut opts = options();
        assert!(external_roles(&opts).is_empty());
        opts.no_plant = true;
        assert_eq!(external_roles(&opts), [ports::NODE_PLANT]);
        opts.no_controller = true;
        assert_eq!(external_roles(&opts), [ports::NODE_PLANT, ports::NODE_CONTROLLER]);
    }

    #[test]
    fn a_live_external_peer_does_not_make_the_instance_in_use() {
        let live = [ports::NODE_PLANT, ports::NODE_MONITOR];
        assert_eq!(in_use(&live, &[ports::NODE_PLANT]), [ports::NODE_MONITOR]);
        assert!(in_use(&[ports::NODE_PLANT], &[ports::NODE_PLANT]).is_empty());
        assert!(in_use(&[], &[]).is_empty());
    }
}
