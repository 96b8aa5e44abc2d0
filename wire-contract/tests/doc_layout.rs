//! The layout tables of docs/wire-contract.md against the Rust types: every field's offset and
//! size, every payload's total size and type name, and no field missing from either side.

use std::collections::BTreeMap;
use std::mem::{offset_of, size_of};
use wire_contract::*;

/// `(field, offset, size)` rows of one payload table.
type Fields = Vec<(String, usize, usize)>;

/// `type name -> (declared size, fields)` from the document.
fn doc_tables() -> BTreeMap<String, (usize, Fields)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/wire-contract.md");
    let text = std::fs::read_to_string(path).expect("docs/wire-contract.md exists");
    let mut out = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in text.lines() {
        if let Some(head) = line.strip_prefix("### `") {
            // ### `acc_hil_v1_SensorSample` (80 bytes): ...
            let (name, rest) = head.split_once('`').expect("closing backtick");
            let size: usize = rest
                .trim_start()
                .strip_prefix('(')
                .and_then(|r| r.split_once(" bytes)"))
                .map(|(n, _)| n.trim().parse().expect("size is a number"))
                .expect("heading states the size as (N bytes)");
            out.insert(name.to_string(), (size, Vec::new()));
            current = Some(name.to_string());
        } else if line.starts_with("## ") {
            current = None;
        } else if let Some(name) = &current
            && line.starts_with('|')
        {
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            if let (Ok(offset), Ok(size)) = (cells[0].parse::<usize>(), cells[1].parse::<usize>()) {
                let entry = out.get_mut(name).expect("inserted");
                entry.1.push((cells[3].to_string(), offset, size));
            }
        }
    }
    out
}

macro_rules! layout {
    ($t:ident { $($f:ident : $ft:ty),* $(,)? }) => {{
        // Exhaustive destructuring: adding a field to the type without listing it here fails
        // to compile, so the check below covers every field.
        #[allow(dead_code)]
        fn exhaustive(v: $t) { let $t { $($f: _),* } = v; }
        (
            <$t as WirePayload>::TYPE_NAME,
            size_of::<$t>(),
            vec![$((stringify!($f).to_string(), offset_of!($t, $f), size_of::<$ft>())),*],
        )
    }};
}

#[test]
fn the_document_states_every_field_where_the_code_has_it() {
    let doc = doc_tables();
    let code = [
        layout!(SensorSample {
            contract_version: u32,
            flags: u32,
            sequence: u64,
            sim_time_s: f64,
            published_monotonic_ns: u64,
            y_measured_m: f64,
            state_measured: [f64; 4],
            reference_m: f64,
        }),
        layout!(ActuatorSample {
            contract_version: u32,
            flags: u32,
            answers_sequence: u64,
            u_command_n: f64,
            sensor_published_monotonic_ns: u64,
            received_monotonic_ns: u64,
            published_monotonic_ns: u64,
        }),
        layout!(ControllerTelemetry {
            contract_version: u32,
            rule_count: u32,
            sequence: u64,
            estimate: [f64; 4],
            q_l: f64,
            execution_ns: u64,
            rule_firing: [f64; MAX_RULES],
        }),
        layout!(GroundTruth {
            contract_version: u32,
            flags: u32,
            sequence: u64,
            sim_time_s: f64,
            state: [f64; 4],
            spring_length_m: f64,
            u_held_n: f64,
            u_applied_n: f64,
        }),
        layout!(StepTiming {
            contract_version: u32,
            answer: u32,
            sequence: u64,
            tick_monotonic_ns: u64,
            wakeup_error_ns: i64,
            round_trip_ns: u64,
            controller_execution_ns: u64,
            misses_total: u64,
        }),
        layout!(Event {
            contract_version: u32,
            kind: u32,
            sequence: u64,
            monotonic_ns: u64,
            value: f64,
            text: [u8; EVENT_TEXT_BYTES],
        }),
        layout!(ControllerInfo {
            contract_version: u32,
            rule_count: u32,
            published_monotonic_ns: u64,
            controller_name: [u8; NAME_BYTES],
            rule_names: [[u8; NAME_BYTES]; MAX_RULES],
        }),
        layout!(PlantInfo {
            contract_version: u32,
            output_count: u32,
            published_monotonic_ns: u64,
            plant_name: [u8; NAME_BYTES],
            output_names: [[u8; NAME_BYTES]; MAX_PLANT_OUTPUTS],
        }),
        layout!(PlantOutputs {
            contract_version: u32,
            output_count: u32,
            sequence: u64,
            sim_time_s: f64,
            values: [f64; MAX_PLANT_OUTPUTS],
        }),
        layout!(BridgeTiming {
            contract_version: u32,
            flags: u32,
            sequence: u64,
            sensor_put_monotonic_ns: u64,
            actuator_received_monotonic_ns: u64,
            outbound_queueing_ns: u64,
            remote_turnaround_ns: u64,
            network_round_trip_ns: u64,
            one_way_latency_ns: u64,
            inbound_queueing_ns: u64,
            bridge_cost_ns: u64,
            remote_bridge_cost_ns: u64,
            bridge_cpu_ns: u64,
            remote_bridge_cpu_ns: u64,
        }),
    ];
    assert_eq!(
        doc.len(),
        code.len(),
        "payload tables in the document: {:?}",
        doc.keys()
    );
    for (name, size, fields) in code {
        let (doc_size, doc_fields) = doc
            .get(name)
            .unwrap_or_else(|| panic!("{name} has no table in the document"));
        assert_eq!(*doc_size, size, "{name}: total size");
        assert_eq!(doc_fields, &fields, "{name}: fields (name, offset, size)");
        // No padding: the fields tile the payload.
        let covered: usize = fields.iter().map(|f| f.2).sum();
        assert_eq!(covered, size, "{name} has padding");
    }
}

#[test]
fn the_document_states_the_qos_of_the_code() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/wire-contract.md");
    let text = std::fs::read_to_string(path).expect("docs/wire-contract.md exists");
    let q = ports::STREAM_QOS;
    for (setting, value) in [
        ("max_publishers", q.max_publishers),
        ("max_subscribers", q.max_subscribers),
        ("max_nodes", q.max_nodes),
        ("history_size", q.history_size),
        ("subscriber_max_buffer_size", q.subscriber_max_buffer_size),
        ("subscriber_max_borrowed_samples", q.subscriber_max_borrowed_samples),
    ] {
        let row = format!("| `{setting}` | {value}");
        assert!(text.contains(&row), "document lacks the row {row:?}");
    }
    for stream in Stream::ALL {
        assert!(
            text.contains(&format!("| `{}` |", stream.name())),
            "stream {} undocumented",
            stream.name()
        );
    }
    assert!(text.contains(&format!("# Wire contract (version {CONTRACT_VERSION})")));
    assert!(text.contains(&format!("`{}`", instance::shm_prefix("<instance>"))));
    assert!(text.contains(&format!("`{}`", instance::root_path("<instance>"))));
}
