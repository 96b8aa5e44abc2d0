//! Gains designed by the project: LQR from weights, Kalman from noise intensities.

use crate::ControllerError;
use crate::config::{DesignDomain, GainConfig, KalmanConfig, STATE_ORDER, StateFeedbackConfig};
use nalgebra::DMatrix;
use plant_rt::TwoMassSpring;

/// The state-feedback gain `K` of a config in the order `[x1, x2, x1_dot, x2_dot]`.
pub fn state_feedback_gain(config: &StateFeedbackConfig, period_s: f64) -> Result<[f64; 4], ControllerError> {
    gain_from(&config.gain, &config.model, period_s)
}

fn gain_from(gain: &GainConfig, model: &TwoMassSpring, period_s: f64) -> Result<[f64; 4], ControllerError> {
    match (&gain.printed, &gain.lqr) {
        (Some(printed), None) => {
            if printed.iter().any(|v| !v.is_finite()) {
                return Err(ControllerError::new(
                    "controller.gain.printed",
                    "expected four finite numbers",
                ));
            }
            let order = gain.printed_state_order.unwrap_or(STATE_ORDER);
            let mut seen = [false; 4];
            let mut k = [0.0; 4];
            for (value, state) in printed.iter().zip(order) {
                let i = state.index();
                if seen[i] {
                    return Err(ControllerError::new(
                        "controller.gain.printed_state_order",
                        "expected each of x1, x2, x1_dot, x2_dot exactly once",
                    ));
                }
                seen[i] = true;
                k[i] = *value;
            }
            Ok(k)
        }
        (None, Some(w)) => {
            if gain.printed_state_order.is_some() {
                return Err(ControllerError::new(
                    "controller.gain.printed_state_order",
                    "only applies to a printed gain",
                ));
            }
            let q = DMatrix::from_fn(4, 4, |i, j| w.q[i][j]);
            let r = DMatrix::from_element(1, 1, w.r);
            if !(w.r.is_finite() && w.r > 0.0) {
                return Err(ControllerError::new(
                    "controller.gain.lqr.r",
                    "expected a finite number > 0",
                ));
            }
            if (&q - q.transpose()).norm() > 1e-12 || q.iter().any(|v| !v.is_finite()) {
                return Err(ControllerError::new(
                    "controller.gain.lqr.q",
                    "expected a finite symmetric 4x4 matrix",
                ));
            }
            let a = model.state_matrix();
            let b = model.control_matrix();
            let k = match w.domain {
                DesignDomain::Continuous => lti::riccati::lqr(&a, &b, &q, &r),
                DesignDomain::Discrete => {
                    let (ad, bd) = lti::state_space::zoh_matrices(&a, &b, period_s);
                    lti::riccati::dlqr(&ad, &bd, &(&q * period_s), &(&r * period_s))
                }
            }
            .map_err(|e| ControllerError::new("controller.gain.lqr", format!("LQR design failed: {e}")))?;
            Ok([k[(0, 0)], k[(0, 1)], k[(0, 2)], k[(0, 3)]])
        }
        _ => Err(ControllerError::new(
            "controller.gain",
            "expected exactly one of `printed` or `lqr`",
        )),
    }
}

/// The Kalman gain `L` of a config, order `[x1, x2, x1_dot, x2_dot]`.
pub fn kalman_gain(config: &KalmanConfig, model: &TwoMassSpring) -> Result<[f64; 4], ControllerError> {
    match (&config.printed_gain, &config.design) {
        (Some(l), None) => {
            if l.iter().any(|v| !v.is_finite()) {
                return Err(ControllerError::new(
                    "controller.estimator.printed_gain",
                    "expected four finite numbers",
                ));
            }
            Ok(*l)
        }
        (None, Some(d)) => {
            let l = kalman_gain_from_noise(model, d.process_noise_q, d.measurement_noise_v)?;
            Ok(l)
        }
        _ => Err(ControllerError::new(
            "controller.estimator",
            "expected exactly one of `printed_gain` or `design`",
        )),
    }
}

/// Continuous Kalman gain for process noise `[control channel, disturbance channel]` with
/// intensity `q` and measurement noise intensity `v` on `y`.
pub fn kalman_gain_from_noise(model: &TwoMassSpring, q: [[f64; 2]; 2], v: f64) -> Result<[f64; 4], ControllerError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(ControllerError::new(
            "controller.estimator.design.measurement_noise_v",
            "expected a finite number > 0",
        ));
    }
    let a = model.state_matrix();
    let mut g = DMatrix::zeros(4, 2);
    g.set_column(0, &model.control_matrix().column(0));
    g.set_column(1, &model.disturbance_matrix().column(0));
    let qm = DMatrix::from_fn(2, 2, |i, j| q[i][j]);
    let l = lti::riccati::kalman_continuous(&a, &g, &model.output_matrix(), &qm, &DMatrix::from_element(1, 1, v))
        .map_err(|e| ControllerError::new("controller.estimator.design", format!("Kalman design failed: {e}")))?;
    Ok([l[(0, 0)], l[(1, 0)], l[(2, 0)], l[(3, 0)]])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_kalman_gain_comes_from_the_noise_variance_not_v_0_01() {
        // The paper prints Q = diag(1, 0), V = 0.01 and K = [41.3051 6.4508 29.1938 20.8062].
        // V = 0.01 gives another gain; V = 0.02^2 (the stated noise std squared) gives the
        // printed one to all printed digits.
        let printed = [41.3051, 6.4508, 29.1938, 20.8062];
        let with_v =
            |v| kalman_gain_from_noise(&TwoMassSpring::NOMINAL, [[1.0, 0.0], [0.0, 0.0]], v).expect("solvable");
        let l = with_v(0.02 * 0.02);
        for (a, b) in l.iter().zip(printed) {
            assert!((a - b).abs() < 6e-5, "{l:?}");
        }
        let l_printed_v = with_v(0.01);
        assert!((l_printed_v[0] - printed[0]).abs() > 10.0);
    }

    /// The printed "LQR gain" K_LQR = [0.8997 3.6077 0.5634 6.5076] is not a state-feedback
    /// gain (it destabilizes the nominal plant): it is the steady-state Kalman gain of the
    /// same plant with the process noise on the disturbance channel (w on m2, intensity 1)
    /// instead of the control channel, and V = 0.02 (the noise std, where eq. (14)'s filter
    /// used its square). That gain matches all printed digits; the control channel, or
    /// V = 0.02^2, gives other gains. Only q_w / V matters, so (1, 0.02) stands for the ratio 50.
    #[test]
    fn printed_lqr_gain_is_a_kalman_gain_with_noise_on_the_disturbance_channel() {
        let printed = [0.8997, 3.6077, 0.5634, 6.5076];
        let l = kalman_gain_from_noise(&TwoMassSpring::NOMINAL, [[0.0, 0.0], [0.0, 1.0]], 0.02).expect("solvable");
        for (a, b) in l.iter().zip(printed) {
            assert!((a - b).abs() < 6e-5, "{l:?}");
        }
        let control_channel =
            kalman_gain_from_noise(&TwoMassSpring::NOMINAL, [[1.0, 0.0], [0.0, 0.0]], 0.02).expect("solvable");
        assert!((control_channel[3] - printed[3]).abs() > 0.5, "{control_channel:?}");
        let variance =
            kalman_gain_from_noise(&TwoMassSpring::NOMINAL, [[0.0, 0.0], [0.0, 1.0]], 0.0004).expect("solvable");
        assert!((variance[3] - printed[3]).abs() > 10.0, "{variance:?}");
        // As a state-feedback gain (u = -K x) it destabilizes the plant: m1's feedback pushes
        // the wrong way on the spring mode.
        let m = TwoMassSpring::NOMINAL;
        let k = DMatrix::from_row_slice(1, 4, &printed);
        let acl = m.state_matrix() - m.control_matrix() * k;
        let unstable = lti::spectrum::spectral_abscissa(&acl).expect("eigenvalues");
        assert!(unstable > 0.5, "{unstable}");
    }
}
