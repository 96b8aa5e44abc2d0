//! The estimators of the QRC controller on a perturbed plant: how well the spring-length
//! estimate follows the true spring, the property the spring model depends on ("the
//! timing of the spring relaxation and the direction of motion", section IV-A), and why the
//! configs use K_I = +20 rather than the printed -20 (docs/qrc.md, "PFI integral sign").

use controller_rt::config::{KalmanConfig, KalmanDesign, PfiConfig};
use controller_rt::estimator::KalmanEstimator;
use lti::Discretization;
use plant_rt::{ActuatorConfig, Plant, TwoMassSpring};

fn kalman() -> KalmanConfig {
    // eq. (14) with V = 0.02^2: the printed gain [41.3051 6.4508 29.1938 20.8062]
    KalmanConfig {
        printed_gain: None,
        design: Some(KalmanDesign {
            process_noise_q: [[1.0, 0.0], [0.0, 0.0]],
            measurement_noise_v: 0.0004,
        }),
        discretization: Discretization::Zoh,
    }
}

fn pfi(k_i: f64) -> PfiConfig {
    PfiConfig {
        integral_distribution_b_i: [0.0, 0.0, -1.0, 1.0],
        integral_gain_k_i: k_i,
        fading_gain_k_f: -1.0,
    }
}

/// Correlation of the estimated and the true L over 40 s of a free vibration (u = 0, no
/// noise) of a plant with spring constant `k`, after 60 s for the filter's transient:
/// cos of the estimate's phase error; negative when a pulse timed by it would pump energy.
fn correlation(k: f64, pfi: Option<&PfiConfig>) -> f64 {
    let model = TwoMassSpring::NOMINAL;
    let mut f = KalmanEstimator::new(&model, &kalman(), pfi, 0.001).expect("filter");
    let plant_model = TwoMassSpring {
        k_n_per_m: k,
        ..TwoMassSpring::NOMINAL
    };
    let mut p = Plant::new(plant_model, ActuatorConfig::default(), 0.001).expect("plant");
    p.apply_impulse_on_m2(1.0);
    let (mut xy, mut xx, mut yy) = (0.0, 0.0, 0.0);
    for n in 0..100_000 {
        let x = *p.state();
        if n >= 60_000 {
            let e = f.estimate();
            let (l, l_hat) = (x[1] - x[0], e[1] - e[0]);
            xy += l * l_hat;
            xx += l * l;
            yy += l_hat * l_hat;
        }
        f.update(0.0, x[1]);
        p.step(0.0);
    }
    xy / (xx * yy).sqrt()
}

#[test]
fn every_filter_is_exact_on_the_nominal_plant() {
    for c in [
        correlation(1.0, None),
        correlation(1.0, Some(&pfi(20.0))),
        correlation(1.0, Some(&pfi(-20.0))),
    ] {
        assert!(c > 0.999, "{c}");
    }
}

#[test]
fn the_printed_integral_sign_loses_the_spring_timing_where_the_plain_filter_keeps_it() {
    // k = 2.5: the plain filter's estimate lags the spring by less than 90 degrees, the PFI
    // filter with K_I = -20 by more (a pulse timed by it pumps), with K_I = +20 by less
    // than the plain one.
    let plain = correlation(2.5, None);
    let printed = correlation(2.5, Some(&pfi(-20.0)));
    let flipped = correlation(2.5, Some(&pfi(20.0)));
    assert!(plain > 0.0, "plain {plain}");
    assert!(printed < 0.0, "K_I = -20: {printed}");
    assert!(flipped > plain, "K_I = +20: {flipped}, plain {plain}");
}

#[test]
fn the_flipped_integral_keeps_the_direction_of_vibration_on_stiffer_springs() {
    // up to k = 4 the K_I = +20 estimate stays within 90 degrees, the plain one not
    assert!(correlation(4.0, Some(&pfi(20.0))) > 0.0);
    assert!(correlation(4.0, None) < 0.0);
}
