//! The end of a run: the monitor finishes its recording, the last events and timing samples
//! come in, the launcher's ports close and the instance's shared memory is removed.

use super::children::{Children, stop_all};
use super::options::RunOptions;
use super::progress::{Observed, Streams};
use super::shm;
use std::time::{Duration, Instant};
use wire_contract::instance::Leftovers;

/// How long the monitor gets to end on its own before it is asked to.
const MONITOR_END_WAIT: Duration = Duration::from_secs(2);
/// How long it then gets to write its file.
const MONITOR_STOP_GRACE: Duration = Duration::from_secs(10);
/// How long the bridge gets to close its Zenoh session.
const BRIDGE_STOP_GRACE: Duration = Duration::from_secs(3);
/// How long external peers get to end before their shared memory is left to them.
const EXTERNAL_PEER_GRACE: Duration = Duration::from_secs(3);

/// Ends the run once the loop is over; returns what was removed of the instance.
pub(super) fn finish(
    children: &mut Children,
    streams: Streams,
    observed: &mut Observed,
    instance: &str,
    opts: &RunOptions,
) -> anyhow::Result<Leftovers> {
    // The monitor records until the end: let it finish its file.
    if let Some(m) = children.monitor.as_mut() {
        let until = Instant::now() + MONITOR_END_WAIT;
        while Instant::now() < until && !m.poll() {
            std::thread::sleep(Duration::from_millis(10));
        }
        stop_all(&mut [m], libc::SIGINT, MONITOR_STOP_GRACE);
    }
    // The last events (the plant's RUN_ENDED, a controller's last words).
    std::thread::sleep(Duration::from_millis(20));
    observed.drain_last(&streams);
    drop(streams);
    // The remote controller's proxy goes with the bridge.
    if let Some(b) = children.bridge.as_mut() {
        stop_all(&mut [b], libc::SIGTERM, BRIDGE_STOP_GRACE);
    }
    let leftovers = shm::release(instance, opts, EXTERNAL_PEER_GRACE)?;
    observed.events.sort();
    Ok(leftovers)
}
