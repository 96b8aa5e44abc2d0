//! The comparison LQR is chosen by the paper's own design rule (section V.C): "the LQR gain
//! was selected so that the peak LQR output was about the same as for the fuzzy controller;
//! in fact, Figure 7 (c) shows that in the range 1 <= k <= 4 the LQR produces a larger peak
//! compensator output". configs/controllers/lqr.toml (Q = C'C) uses R = 0.19: its peak |u|
//! after the unit impulse is above QRC B's (FSFB, with the paper's noise) at every k of
//! Figure 7 in [1, 4] and within 5 % of it, and R = 0.2, the next larger R of two significant
//! digits, is not above it everywhere.

use hil_runtime::run_config::RunConfig;
use std::path::Path;
use testbench::reproduction::runner::{Point, Prepared, RunOptions};

fn load(name: &str) -> RunConfig {
    RunConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)).expect("valid config")
}

fn peak_u(p: &Prepared, k: f64) -> f64 {
    let options = RunOptions {
        duration_s: Some(15.0),
        ..Default::default()
    };
    p.run(&Point::of(p).with_k(k), &options)
        .expect("runs")
        .metrics
        .u_abs_max_n
}

fn with_r(mut config: RunConfig, r: f64) -> Prepared {
    let mut value = serde_json::to_value(&config.controller).expect("json");
    let weights = value
        .pointer_mut("/gain/lqr/r")
        .expect("the LQR config is designed from weights");
    *weights = serde_json::json!(r);
    config.controller = serde_json::from_value(value).expect("controller");
    Prepared::new(config).expect("builds")
}

#[test]
fn the_lqr_peak_output_is_matched_to_qrc_b_and_larger_for_k_1_to_4() {
    let lqr_config = load("scenario1_lqr.toml");
    let r = serde_json::to_value(&lqr_config.controller).expect("json")["gain"]["lqr"]["r"]
        .as_f64()
        .expect("r");
    assert_eq!(r, 0.19);
    let lqr = Prepared::new(lqr_config.clone()).expect("builds");
    let qrc = Prepared::new(load("scenario1_qrc_b_fsfb.toml")).expect("builds");
    let next = with_r(lqr_config, 0.2);
    let mut next_above_everywhere = true;
    for k in [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0] {
        let (l, q) = (peak_u(&lqr, k), peak_u(&qrc, k));
        assert!(l > q, "k = {k}: LQR peak {l:.3} not above QRC B's {q:.3}");
        assert!(l < 1.05 * q, "k = {k}: LQR peak {l:.3} not about QRC B's {q:.3}");
        next_above_everywhere &= peak_u(&next, k) > q;
    }
    assert!(
        !next_above_everywhere,
        "R = 0.2 would also satisfy the rule: R is not the largest"
    );
}
