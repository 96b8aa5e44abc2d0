//! `[bridge]`: plant and controller on two hosts, joined by the Zenoh bridge
//! (docs/cross-host.md). Unknown fields are refused; every error names the field and what
//! was expected (the loader adds the file).
//!
//! ```toml
//! [bridge]
//! remote_controller = true            # testbench run: a plant-side bridge, no local controller-rt
//! listen = ["tcp/10.0.0.1:7447"]      # where this host's bridge accepts the other side
//! connect = []                        # or: the other side's bridge, retried until it is there
//! tls_ca_file = "certs/ca.pem"        # mutual TLS: all three, endpoints tls/...
//! tls_certificate_file = "certs/plant.pem"
//! tls_private_key_file = "certs/plant.key"
//! ```

use config_file::FieldError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[bridge]` section. Absent: plant and controller on one host, no bridge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    /// The controller runs on another host: `testbench run` starts the plant-side bridge as a
    /// child and no controller-rt.
    #[serde(default)]
    pub remote_controller: bool,
    /// Zenoh endpoints this host's bridge listens on (`tcp/<address>:<port>`, or `tls/...`
    /// with TLS); none: it listens nowhere.
    #[serde(default)]
    pub listen: Vec<String>,
    /// Zenoh endpoints of the other host's bridge; it connects to these only.
    #[serde(default)]
    pub connect: Vec<String>,
    /// PEM file of the certificate authority that signed both bridges' certificates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tls_ca_file: Option<PathBuf>,
    /// PEM file of this host's bridge certificate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tls_certificate_file: Option<PathBuf>,
    /// PEM file of its private key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tls_private_key_file: Option<PathBuf>,
    /// Zenoh's link lease, s: a link silent this long is lost (and the remote peer with it).
    #[serde(default = "default_lease")]
    pub lease_s: f64,
    /// How long the bridge sleeps when nothing came, s.
    #[serde(default = "default_poll")]
    pub poll_interval_s: f64,
}

fn default_lease() -> f64 {
    1.0
}
fn default_poll() -> f64 {
    50e-6
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            remote_controller: false,
            listen: Vec::new(),
            connect: Vec::new(),
            tls_ca_file: None,
            tls_certificate_file: None,
            tls_private_key_file: None,
            lease_s: default_lease(),
            poll_interval_s: default_poll(),
        }
    }
}

/// The three TLS files, when all are given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsPaths {
    /// The authority's certificate.
    pub ca: PathBuf,
    /// This bridge's certificate.
    pub certificate: PathBuf,
    /// Its private key.
    pub private_key: PathBuf,
}

impl BridgeConfig {
    /// Relative `*_file` paths made relative to the config's folder `base`.
    pub fn resolve_paths(&mut self, base: &Path) {
        for p in [
            &mut self.tls_ca_file,
            &mut self.tls_certificate_file,
            &mut self.tls_private_key_file,
        ]
        .into_iter()
        .flatten()
        {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
    }

    /// The TLS files, or none; an error if only some are given.
    pub fn tls(&self) -> Result<Option<TlsPaths>, FieldError> {
        match (
            &self.tls_ca_file,
            &self.tls_certificate_file,
            &self.tls_private_key_file,
        ) {
            (None, None, None) => Ok(None),
            (Some(ca), Some(c), Some(k)) => Ok(Some(TlsPaths {
                ca: ca.clone(),
                certificate: c.clone(),
                private_key: k.clone(),
            })),
            _ => Err(FieldError::new(
                "bridge.tls_ca_file",
                "expected all three of tls_ca_file, tls_certificate_file and tls_private_key_file, or none",
            )),
        }
    }

    /// Checks what serde cannot: endpoints of the form `<protocol>/<address>`, the protocol
    /// that matches TLS, the timings.
    pub fn validate(&self) -> Result<(), FieldError> {
        let tls = self.tls()?.is_some();
        let protocol = if tls { "tls" } else { "tcp" };
        for (field, list) in [("bridge.listen", &self.listen), ("bridge.connect", &self.connect)] {
            for (i, e) in list.iter().enumerate() {
                let ok = e
                    .split_once('/')
                    .is_some_and(|(p, addr)| p == protocol && addr.contains(':') && !addr.is_empty());
                if !ok {
                    return Err(FieldError::new(
                        format!("{field}[{i}]"),
                        format!(
                            "expected an endpoint \"{protocol}/<address>:<port>\"{}, got {e:?}",
                            if tls { " (TLS is configured)" } else { "" }
                        ),
                    ));
                }
            }
        }
        if self.remote_controller && self.listen.is_empty() && self.connect.is_empty() {
            return Err(FieldError::new(
                "bridge.listen",
                "expected at least one endpoint in listen or connect with remote_controller = true",
            ));
        }
        if !(self.lease_s.is_finite() && self.lease_s >= 0.1) {
            return Err(FieldError::new(
                "bridge.lease_s",
                format!("expected a number >= 0.1 s, got {}", self.lease_s),
            ));
        }
        if !(self.poll_interval_s.is_finite() && self.poll_interval_s > 0.0 && self.poll_interval_s <= 0.01) {
            return Err(FieldError::new(
                "bridge.poll_interval_s",
                format!("expected a number in (0, 0.01] s, got {}", self.poll_interval_s),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `[bridge]` table given as JSON (serde refuses unknown fields the same way as in TOML).
    fn parse(json: &str) -> Result<BridgeConfig, String> {
        let c: BridgeConfig = serde_json::from_str(json).map_err(|e| e.to_string())?;
        c.validate().map_err(|e| format!("{}: {}", e.field, e.message))?;
        Ok(c)
    }

    #[test]
    fn endpoints_timings_and_tls_are_checked_with_the_field_named() {
        let c = parse(r#"{"remote_controller": true, "listen": ["tcp/10.0.0.1:7447"]}"#).expect("valid");
        assert!(c.remote_controller && c.tls().expect("tls").is_none());
        let e = parse(r#"{"remote_controller": true}"#).expect_err("no endpoint");
        assert!(e.starts_with("bridge.listen:"), "{e}");
        let e = parse(r#"{"connect": ["10.0.0.1:7447"]}"#).expect_err("no protocol");
        assert!(e.starts_with("bridge.connect[0]: expected an endpoint \"tcp/"), "{e}");
        let e = parse(r#"{"tls_ca_file": "ca.pem"}"#).expect_err("partial TLS");
        assert!(e.starts_with("bridge.tls_ca_file: expected all three"), "{e}");
        let e = parse(
            r#"{"tls_ca_file": "a", "tls_certificate_file": "b", "tls_private_key_file": "c", "listen": ["tcp/1.2.3.4:1"]}"#,
        )
        .expect_err("tcp with TLS");
        assert!(e.contains("\"tls/<address>:<port>\" (TLS is configured)"), "{e}");
        let e = parse(r#"{"poll_interval_s": 0.5}"#).expect_err("slow poll");
        assert!(e.starts_with("bridge.poll_interval_s:"), "{e}");
        let e = parse(r#"{"listen_on": []}"#).expect_err("unknown field");
        assert!(e.contains("listen_on"), "{e}");
    }
}
