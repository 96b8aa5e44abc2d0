//! The full time series of a run as CSV: one row per controller sample.

use crate::closed_loop::Sample;
use std::io::Write;

/// Column names, in order, with units.
pub const CSV_HEADER: &str = "step,time_s,reference_m,y_measured_m,x1_m,x2_m,x1_dot_m_per_s,x2_dot_m_per_s,spring_length_m,u_command_n,u_applied_n";

/// Writes one sample as a CSV row. Floats use Rust's shortest round-trip form, so the file
/// reproduces the run bit for bit.
pub fn write_row(out: &mut impl Write, s: &Sample) -> std::io::Result<()> {
    writeln!(
        out,
        "{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
        s.step,
        s.time_s,
        s.reference_m,
        s.y_measured_m,
        s.state[0],
        s.state[1],
        s.state[2],
        s.state[3],
        s.spring_length_m,
        s.u_command_n,
        s.u_applied_n
    )
}
