//! The wire contract between plant-rt, controller-rt, the monitor and any foreign peer.
//!
//! Every payload is `#[repr(C)]`, fixed-size, made of `u32`, `u64`, `i64` and `f64` fields
//! only (little-endian on every supported target), and starts with `contract_version`.
//! iceoryx2 checks only a payload's type name, size and alignment when a port connects, so
//! the contract version is part of every type name (`acc_hil_v1_...`): a peer built against
//! another version is refused at connection time, and a sample whose `contract_version`
//! field disagrees is refused and counted by the receiver.
//!
//! The authoritative description for foreign peers is `docs/wire-contract.md`; the test
//! `wire-contract/tests/doc_layout.rs` checks that document's offsets against these types.
//!
//! - [`samples`]: the payloads; [`services`]: stream and service names;
//! - [`instance`]: the per-instance iceoryx2 config (prefix, root path) and its cleanup;
//! - [`ports`]: opening services and ports with the contract's QoS, node names, liveness;
//! - [`validate`]: checks of received samples;
//! - [`clock`]: CLOCK_MONOTONIC, the clock of every timestamp of the contract.
#![warn(missing_docs)]

pub mod clock;
pub mod instance;
pub mod ports;
pub mod samples;
pub mod services;
pub mod validate;

pub use samples::*;
pub use services::*;

/// Version of this contract. Bumped on any change of an existing payload, service name or
/// protocol rule; it is also spelled in every payload type name. A new optional stream that a
/// peer of this version may ignore (`plant_info`, `plant_outputs`, `bridge_timing`) is added
/// without a bump.
pub const CONTRACT_VERSION: u32 = 1;
