//! The Zenoh session of a bridge: a peer that listens only where it is told, connects only to
//! the configured endpoints, scouts nothing (multicast and gossip off), admits one remote
//! session at a time (the other host's bridge, or a controller that speaks Zenoh: a second
//! peer is refused while it is there) and, with TLS, admits only peers whose certificate the
//! configured authority signed (mutual TLS).

use crate::{BridgeError, BridgeSettings, zerr};

/// A JSON string literal of `s` (JSON5 reads JSON).
fn json_str(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| json_str(s)).collect();
    format!("[{}]", quoted.join(", "))
}

/// The session's config as JSON5 text (what [`zenoh_config`] parses; shown by the bridge's
/// `--print-zenoh-config` and documented in docs/cross-host.md).
pub fn zenoh_config_text(s: &BridgeSettings) -> String {
    let lease_ms = s.lease.as_millis().max(100);
    let tls = match &s.tls {
        None => String::new(),
        Some(t) => {
            let p = |p: &std::path::Path| json_str(&p.to_string_lossy());
            format!(
                r#", tls: {{ root_ca_certificate: {ca}, listen_private_key: {key}, listen_certificate: {cert},
                  enable_mtls: true, connect_private_key: {key}, connect_certificate: {cert},
                  verify_name_on_connect: false }}"#,
                ca = p(&t.root_ca_certificate),
                key = p(&t.private_key),
                cert = p(&t.certificate),
            )
        }
    };
    // Only the protocol of the configured transport is admitted: a plain TCP peer cannot
    // open a session with a TLS bridge.
    let protocols = if s.tls.is_some() { r#"["tls"]"# } else { r#"["tcp"]"# };
    format!(
        r#"{{
  mode: "peer",
  listen: {{ endpoints: {listen} }},
  connect: {{ endpoints: {connect}, timeout_ms: -1, exit_on_failure: false,
             retry: {{ period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2 }} }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  transport: {{ unicast: {{ max_sessions: 1 }}, link: {{ protocols: {protocols}, tx: {{ lease: {lease_ms}, keep_alive: 4, queue: {{ batching: {{ enabled: false }} }} }}{tls} }} }},
  timestamping: {{ enabled: false }}
}}"#,
        listen = json_list(&s.listen),
        connect = json_list(&s.connect),
    )
}

/// The session's Zenoh config ([`zenoh_config_text`] parsed).
pub fn zenoh_config(s: &BridgeSettings) -> Result<zenoh::Config, BridgeError> {
    if s.listen.is_empty() && s.connect.is_empty() {
        return Err(BridgeError::Settings(
            "neither listen nor connect endpoints: the bridge would reach nobody; expected at least one (e.g. listen = [\"tcp/10.0.0.1:7447\"] on one side, connect = [\"tcp/10.0.0.1:7447\"] on the other)".into(),
        ));
    }
    zenoh::Config::from_json5(&zenoh_config_text(s)).map_err(|e| zerr("config", e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Side;

    #[test]
    fn the_config_scouts_nothing_and_names_only_the_given_endpoints() {
        let mut s = BridgeSettings::new("demo", Side::Plant);
        assert!(zenoh_config(&s).is_err(), "no endpoint at all is refused");
        s.listen = vec!["tcp/10.0.0.1:7447".into()];
        let text = zenoh_config_text(&s);
        assert!(text.contains(r#"multicast: { enabled: false }"#), "{text}");
        assert!(text.contains(r#"gossip: { enabled: false }"#), "{text}");
        assert!(text.contains(r#"endpoints: ["tcp/10.0.0.1:7447"]"#), "{text}");
        assert!(text.contains(r#"connect: { endpoints: []"#), "{text}");
        assert!(text.contains("max_sessions: 1 "), "one remote session: {text}");
        zenoh_config(&s).expect("a valid zenoh config");
        s.tls = Some(crate::TlsFiles {
            root_ca_certificate: "/x/ca.pem".into(),
            certificate: "/x/cert \"q\".pem".into(),
            private_key: "/x/key.pem".into(),
        });
        let text = zenoh_config_text(&s);
        assert!(text.contains("enable_mtls: true"), "{text}");
        assert!(text.contains(r#"protocols: ["tls"]"#), "{text}");
        assert!(text.contains(r#""/x/cert \"q\".pem""#), "quotes escaped: {text}");
    }
}
