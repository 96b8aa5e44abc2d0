//! Membership functions: triangle, trapezoid, open shoulders, Gaussian and generalized bell.
//!
//! Every function is validated when it is built (ordered breakpoints, positive widths, finite
//! numbers) and evaluates in a few floating-point operations without allocation.

use super::FuzzyError;
use super::config::TermConfig;

/// A membership function `mu(x)` with values in `[0, 1]`.
///
/// The four piecewise-linear shapes share one representation, a trapezoid `a <= b <= c <= d`
/// whose left shoulder has `a = b = -inf` and whose right shoulder has `c = d = +inf`, so a
/// triangle `[a, b, c]` is the trapezoid `[a, b, b, c]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MembershipFunction {
    /// Piecewise linear: 0 below `a`, rising to 1 at `b`, 1 up to `c`, falling to 0 at `d`.
    /// `a == b` (or `c == d`) is a vertical edge: the value there is 1.
    Trapezoid {
        /// Start of the rising edge (`-inf` for a left shoulder).
        a: f64,
        /// Start of the plateau (`-inf` for a left shoulder).
        b: f64,
        /// End of the plateau (`+inf` for a right shoulder).
        c: f64,
        /// End of the falling edge (`+inf` for a right shoulder).
        d: f64,
    },
    /// `exp(-(x - mean)^2 / (2 sigma^2))`.
    Gaussian {
        /// Centre.
        mean: f64,
        /// Standard deviation, > 0.
        sigma: f64,
    },
    /// Generalized bell `1 / (1 + |(x - center) / half_width|^(2 slope))` (Matlab `gbellmf`
    /// with `a = half_width`, `b = slope`, `c = center`): 0.5 at `center +- half_width`.
    Bell {
        /// Centre.
        center: f64,
        /// Half width at half height, > 0.
        half_width: f64,
        /// Steepness `b`, > 0.
        slope: f64,
    },
}

impl MembershipFunction {
    /// A triangle with feet `a`, `c` and peak `b`: needs `a <= b <= c`, `a < c`, all finite.
    pub fn triangle(a: f64, b: f64, c: f64) -> Result<Self, String> {
        finite(&[a, b, c])?;
        if !(a <= b && b <= c && a < c) {
            return Err(format!(
                "expected [a, b, c] with a <= b <= c and a < c, got [{a}, {b}, {c}]"
            ));
        }
        Ok(Self::Trapezoid { a, b, c: b, d: c })
    }

    /// A trapezoid with feet `a`, `d` and plateau `[b, c]`: needs `a <= b <= c <= d`, `a < d`.
    pub fn trapezoid(a: f64, b: f64, c: f64, d: f64) -> Result<Self, String> {
        finite(&[a, b, c, d])?;
        if !(a <= b && b <= c && c <= d && a < d) {
            return Err(format!(
                "expected [a, b, c, d] with a <= b <= c <= d and a < d, got [{a}, {b}, {c}, {d}]"
            ));
        }
        Ok(Self::Trapezoid { a, b, c, d })
    }

    /// An open left shoulder: 1 for every `x <= c`, falling to 0 at `d` (`c <= d`).
    pub fn left_shoulder(c: f64, d: f64) -> Result<Self, String> {
        finite(&[c, d])?;
        if c > d {
            return Err(format!(
                "expected [c, d] with c <= d (1 up to c, 0 from d), got [{c}, {d}]"
            ));
        }
        Ok(Self::Trapezoid {
            a: f64::NEG_INFINITY,
            b: f64::NEG_INFINITY,
            c,
            d,
        })
    }

    /// An open right shoulder: 0 up to `a`, rising to 1 at `b` and 1 for every `x >= b`.
    pub fn right_shoulder(a: f64, b: f64) -> Result<Self, String> {
        finite(&[a, b])?;
        if a > b {
            return Err(format!(
                "expected [a, b] with a <= b (0 up to a, 1 from b), got [{a}, {b}]"
            ));
        }
        Ok(Self::Trapezoid {
            a,
            b,
            c: f64::INFINITY,
            d: f64::INFINITY,
        })
    }

    /// A Gaussian with `sigma > 0`.
    pub fn gaussian(mean: f64, sigma: f64) -> Result<Self, String> {
        finite(&[mean, sigma])?;
        if sigma <= 0.0 {
            return Err(format!("expected sigma > 0, got {sigma}"));
        }
        Ok(Self::Gaussian { mean, sigma })
    }

    /// A generalized bell with `half_width > 0` and `slope > 0`.
    pub fn bell(center: f64, half_width: f64, slope: f64) -> Result<Self, String> {
        finite(&[center, half_width, slope])?;
        if half_width <= 0.0 {
            return Err(format!("expected half_width > 0, got {half_width}"));
        }
        if slope <= 0.0 {
            return Err(format!("expected slope > 0, got {slope}"));
        }
        Ok(Self::Bell {
            center,
            half_width,
            slope,
        })
    }

    /// Builds the function a term of the config describes; `field` is the term's config
    /// path (e.g. `inputs[0].terms[2]`), used in errors. Exactly one shape must be given.
    pub fn from_term(term: &TermConfig, field: &str) -> Result<Self, FuzzyError> {
        let mut found: Option<(&str, Result<Self, String>)> = None;
        let mut set = |key: &'static str, value: Result<Self, String>| -> Result<(), FuzzyError> {
            if let Some((first, _)) = &found {
                return Err(FuzzyError::new(
                    field,
                    format!(
                        "term `{}` gives both `{first}` and `{key}`; give exactly one shape",
                        term.name
                    ),
                ));
            }
            found = Some((key, value));
            Ok(())
        };
        if let Some([a, b, c]) = term.triangle {
            set("triangle", Self::triangle(a, b, c))?;
        }
        if let Some([a, b, c, d]) = term.trapezoid {
            set("trapezoid", Self::trapezoid(a, b, c, d))?;
        }
        if let Some([c, d]) = term.left_shoulder {
            set("left_shoulder", Self::left_shoulder(c, d))?;
        }
        if let Some([a, b]) = term.right_shoulder {
            set("right_shoulder", Self::right_shoulder(a, b))?;
        }
        if let Some(g) = term.gaussian {
            set("gaussian", Self::gaussian(g.mean, g.sigma))?;
        }
        if let Some(b) = term.bell {
            set("bell", Self::bell(b.center, b.half_width, b.slope))?;
        }
        match found {
            Some((_, Ok(mf))) => Ok(mf),
            Some((key, Err(message))) => Err(FuzzyError::new(format!("{field}.{key}"), message)),
            None => Err(FuzzyError::new(
                field,
                format!(
                    "term `{}` has no shape; expected one of triangle, trapezoid, left_shoulder, right_shoulder, \
                     gaussian, bell",
                    term.name
                ),
            )),
        }
    }

    /// The membership degree of `x`, in `[0, 1]` (0 for NaN).
    #[inline]
    pub fn degree(&self, x: f64) -> f64 {
        match *self {
            Self::Trapezoid { a, b, c, d } => trapezoid_degree(a, b, c, d, x),
            Self::Gaussian { mean, sigma } => {
                let z = (x - mean) / sigma;
                let v = (-0.5 * z * z).exp();
                if v.is_nan() { 0.0 } else { v }
            }
            Self::Bell {
                center,
                half_width,
                slope,
            } => bell_degree(x, center, half_width, |u| match integer_exponent(slope) {
                Some(n) => powi_by_squaring(u, n),
                None => u.powf(2.0 * slope),
            }),
        }
    }

    /// Whether the function is piecewise linear (a trapezoid, triangle or shoulder), so that
    /// a clipped aggregate of such functions can be integrated exactly.
    pub fn is_piecewise_linear(&self) -> bool {
        matches!(self, Self::Trapezoid { .. })
    }

    /// The largest degree the function takes on `[lo, hi]` (every shape here is unimodal,
    /// so it is the degree at the point of `[lo, hi]` nearest the peak or plateau).
    pub fn max_on(&self, lo: f64, hi: f64) -> f64 {
        let nearest = |p: f64, q: f64| {
            // the point of [lo, hi] nearest the interval [p, q]
            if hi < p {
                hi
            } else if lo > q {
                lo
            } else {
                lo.max(p)
            }
        };
        match *self {
            Self::Trapezoid { b, c, .. } => self.degree(nearest(b, c)),
            Self::Gaussian { mean, .. } => self.degree(nearest(mean, mean)),
            Self::Bell { center, .. } => self.degree(nearest(center, center)),
        }
    }

    /// The largest slope `|mu'(x)|` of the function, used in the grid-centroid error bound.
    pub fn max_slope(&self) -> f64 {
        match *self {
            Self::Trapezoid { a, b, c, d } => {
                let rise = if b > a && a.is_finite() { 1.0 / (b - a) } else { 0.0 };
                let fall = if d > c && d.is_finite() { 1.0 / (d - c) } else { 0.0 };
                // a vertical edge has an unbounded slope, but on a grid it only costs one cell
                // (see the grid bound); the finite slopes are what the bound multiplies by h.
                rise.max(fall)
            }
            // max of |d/dx exp(-z^2/2)| is at |z| = 1: 1 / (sigma sqrt(e))
            Self::Gaussian { sigma, .. } => 1.0 / (sigma * std::f64::consts::E.sqrt()),
            Self::Bell { half_width, slope, .. } => {
                if slope < 0.5 {
                    return f64::INFINITY;
                }
                // mu = 1/(1+s), s = u^(2b), u = |x-c|/a: |dmu/dx| = (2b/a) s^(1-1/(2b)) / (1+s)^2,
                // largest at s* = (2b-1)/(2b+1)
                let s = (2.0 * slope - 1.0) / (2.0 * slope + 1.0);
                let g = if s > 0.0 {
                    s.powf(1.0 - 1.0 / (2.0 * slope)) / ((1.0 + s) * (1.0 + s))
                } else {
                    1.0 // slope = 0.5: |x - c| kink, slope 1/a at the centre
                };
                2.0 * slope / half_width * g
            }
        }
    }

    /// The breakpoints of a piecewise-linear function that are finite (`a, b, c, d`), for
    /// exact integration; empty for smooth shapes.
    pub(crate) fn knots(&self) -> [f64; 4] {
        match *self {
            Self::Trapezoid { a, b, c, d } => [a, b, c, d],
            _ => [f64::NAN; 4],
        }
    }

    /// The branch-free form of a trapezoid ([`Ramps`]), if it has one.
    pub(crate) fn ramps(&self) -> Option<Ramps> {
        match *self {
            Self::Trapezoid { a, b, c, d } => Ramps::new([a, b, c, d]),
            _ => None,
        }
    }

    /// Whether `vertical` edges (a == b or c == d, finite) exist: these need no special care
    /// in the exact integration but count as a jump in the grid bound.
    pub(crate) fn jump_count(&self) -> usize {
        match *self {
            Self::Trapezoid { a, b, c, d } => {
                usize::from(a == b && a.is_finite()) + usize::from(c == d && d.is_finite())
            }
            _ => 0,
        }
    }
}

/// Whether the trapezoid `[a, b, c, d]` is ordered and each edge is vertical (`a == b`,
/// `c == d`, possibly infinite: a shoulder) or has finite ends, so that its edges can be
/// written in closed form ([`Ramps`], the centroid of separated terms). A sloped edge out to
/// infinity is not.
pub(crate) fn closed_form_edges(k: &[f64; 4]) -> bool {
    let [a, b, c, d] = *k;
    let rising = a == b || (a.is_finite() && b.is_finite());
    let falling = c == d || (c.is_finite() && d.is_finite());
    rising && falling && a <= b && b <= c && c <= d
}

/// A trapezoid `[a, b, c, d]` compiled for evaluation without branches:
/// `mu(x) = clamp(min((x - a) rise, (d - x) fall), 0, 1)` with `rise = 1 / (b - a)` and
/// `fall = 1 / (d - c)` (infinite for a vertical edge). It agrees with [`trapezoid_degree`]
/// to rounding (the reciprocal is taken once), not bit for bit. The branches of that form
/// are mispredicted as the input moves across the terms; these selections are not.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Ramps {
    a: f64,
    rise: f64,
    d: f64,
    fall: f64,
}

impl Ramps {
    /// The compiled form, if [`closed_form_edges`] (otherwise [`trapezoid_degree`] is used).
    pub(crate) fn new(knots: [f64; 4]) -> Option<Self> {
        let [a, b, c, d] = knots;
        closed_form_edges(&knots).then(|| Self {
            a,
            rise: if b > a { 1.0 / (b - a) } else { f64::INFINITY },
            d,
            fall: if d > c { 1.0 / (d - c) } else { f64::INFINITY },
        })
    }

    /// `mu(x)` for a finite `x`. At a vertical edge `0 x inf` is NaN, and each selection
    /// then takes its other operand, which gives the edge's value 1 as
    /// [`trapezoid_degree`] does.
    #[inline(always)]
    pub(crate) fn degree(&self, x: f64) -> f64 {
        ramp_degree(x, self.a, self.rise, self.d, self.fall)
    }
}

/// [`Ramps::degree`] of the ramps `a, rise, d, fall`, the one formula of both forms.
#[inline(always)]
fn ramp_degree(x: f64, a: f64, rise: f64, d: f64, fall: f64) -> f64 {
    let up = (x - a) * rise;
    let down = (d - x) * fall;
    let m = if up < down { up } else { down };
    let v = if m < 1.0 { m } else { 1.0 };
    if v > 0.0 { v } else { 0.0 }
}

/// The bell `1 / (1 + power(|(x - center) / half_width|))`, 0 where that is NaN.
#[inline(always)]
fn bell_degree(x: f64, center: f64, half_width: f64, power: impl Fn(f64) -> f64) -> f64 {
    let u = ((x - center) / half_width).abs();
    let v = 1.0 / (1.0 + power(u));
    if v.is_nan() { 0.0 } else { v }
}

/// A bell's exponent `2 slope` when it is an integer in `1..=64` (the usual slopes 1, 1.5,
/// 2, ...): raised by multiplications, some ulps from `powf` and several times cheaper.
fn integer_exponent(slope: f64) -> Option<u32> {
    let e = 2.0 * slope;
    ((1.0..=64.0).contains(&e) && f64::from(e as u32) == e).then_some(e as u32)
}

/// `x.powi(n)` for `n >= 1` as compiler-builtins' `__powidf2` computes it, square and
/// multiply from the lowest bit, but inline: the same operations in the same order, so the
/// same bits (`powi_by_squaring_is_powi_bit_for_bit`).
#[inline(always)]
fn powi_by_squaring(mut x: f64, mut n: u32) -> f64 {
    let mut r = 1.0;
    loop {
        if n & 1 != 0 {
            r *= x;
        }
        n >>= 1;
        if n == 0 {
            return r;
        }
        x *= x;
    }
}

/// A term's membership function as the step evaluates it, term by term. A bell with an
/// integer exponent has it decided at load, where [`MembershipFunction::degree`] decides it
/// at every call (the same bits). A trapezoid of an input whose terms are all trapezoids
/// takes its [`Ramps`] (equal to rounding, see [`Ramps`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum CompiledTerm {
    /// A trapezoid's ramps.
    Ramps(Ramps),
    /// A bell whose `2 slope` is the integer `exponent`.
    IntegerBell {
        /// Centre.
        center: f64,
        /// Half width at half height.
        half_width: f64,
        /// `2 slope`.
        exponent: u32,
    },
    /// Any other term.
    Shape(MembershipFunction),
}

impl CompiledTerm {
    /// The compiled form of `mf`.
    pub(crate) fn new(mf: MembershipFunction) -> Self {
        match mf {
            MembershipFunction::Bell {
                center,
                half_width,
                slope,
            } => match integer_exponent(slope) {
                Some(exponent) => Self::IntegerBell {
                    center,
                    half_width,
                    exponent,
                },
                None => Self::Shape(mf),
            },
            _ => Self::Shape(mf),
        }
    }

    /// The degree of `x`, finite.
    #[inline(always)]
    pub(crate) fn degree(&self, x: f64) -> f64 {
        match *self {
            Self::IntegerBell {
                center,
                half_width,
                exponent,
            } => bell_degree(x, center, half_width, |u| powi_by_squaring(u, exponent)),
            Self::Ramps(r) => r.degree(x),
            Self::Shape(mf) => mf.degree(x),
        }
    }
}

/// The most terms of one input a [`RampBlock`] holds.
pub(crate) const BLOCK_LANES: usize = 8;

/// The [`Ramps`] of one input's terms as four arrays, padded to [`BLOCK_LANES`], so that
/// all its degrees are one fixed-length, branch-free pass (`N` lanes, the term count rounded
/// up to even: whole pairs of SIMD lanes) with no loop count, remainder or gather. Each lane
/// is [`Ramps::degree`], operation for operation, so the degrees are its bits. A padding
/// lane has `a = d = rise = fall = 0`: its degree is 0 (`x` is finite) and is never read.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct RampBlock {
    a: [f64; BLOCK_LANES],
    rise: [f64; BLOCK_LANES],
    d: [f64; BLOCK_LANES],
    fall: [f64; BLOCK_LANES],
}

impl RampBlock {
    /// The block of `ramps` with its lane count (2, 4, 6 or 8), if there are at most
    /// [`BLOCK_LANES`].
    pub(crate) fn new(ramps: &[Ramps]) -> Option<(Self, usize)> {
        if ramps.is_empty() || ramps.len() > BLOCK_LANES {
            return None;
        }
        let mut block = Self {
            a: [0.0; BLOCK_LANES],
            rise: [0.0; BLOCK_LANES],
            d: [0.0; BLOCK_LANES],
            fall: [0.0; BLOCK_LANES],
        };
        for (i, r) in ramps.iter().enumerate() {
            block.a[i] = r.a;
            block.rise[i] = r.rise;
            block.d[i] = r.d;
            block.fall[i] = r.fall;
        }
        Some((block, ramps.len().div_ceil(2) * 2))
    }

    /// The degrees of the first `N` lanes at a finite `x`.
    #[inline(always)]
    pub(crate) fn degrees<const N: usize>(&self, x: f64, out: &mut [f64; N]) {
        const { assert!(N <= BLOCK_LANES) };
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = ramp_degree(x, self.a[i], self.rise[i], self.d[i], self.fall[i]);
        }
    }
}

/// `mu(x)` of the trapezoid `[a, b, c, d]` (shoulders have infinite `a = b` or `c = d`).
/// Never divides by zero: each ratio is reached only when its denominator is positive.
/// (A branch-free form with one division always taken measured slower on the QRC step:
/// most terms are 0 or 1 at a given input, so the branches skip most divisions.)
#[inline(always)]
pub(crate) fn trapezoid_degree(a: f64, b: f64, c: f64, d: f64, x: f64) -> f64 {
    if x < a || x > d || x.is_nan() {
        0.0
    } else if x < b {
        (x - a) / (b - a)
    } else if x <= c {
        1.0
    } else {
        (d - x) / (d - c)
    }
}

fn finite(values: &[f64]) -> Result<(), String> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(format!("expected finite numbers, got {values:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powi_by_squaring_is_powi_bit_for_bit() {
        let mut rnd = crate::fuzzy::test_support::uniform(0x3c6e_f372_fe94_f82b);
        let mut cases = 0;
        for _ in 0..20_000 {
            // magnitudes from 1e-40 to 1e40 (products that overflow, underflow and go subnormal)
            let x = (rnd() - 0.5).signum() * 10f64.powf(80.0 * rnd() - 40.0);
            for n in 1..=64u32 {
                assert_eq!(powi_by_squaring(x, n).to_bits(), x.powi(n as i32).to_bits(), "{x}^{n}");
                cases += 1;
            }
        }
        for x in [0.0, -0.0, 1.0, -1.0, f64::MIN_POSITIVE, f64::INFINITY, f64::NAN] {
            for n in 1..=64u32 {
                assert_eq!(powi_by_squaring(x, n).to_bits(), x.powi(n as i32).to_bits(), "{x}^{n}");
            }
        }
        assert!(cases > 1_000_000);
    }

    #[test]
    fn compiled_terms_give_the_degrees_of_their_shapes_bit_for_bit() {
        let shapes = [
            MembershipFunction::bell(0.0, 0.1875, 2.0),
            MembershipFunction::bell(-0.3, 0.5, 0.5),
            MembershipFunction::bell(1.0, 2.0, 1.5),
            MembershipFunction::bell(0.2, 0.7, 32.0),
            MembershipFunction::bell(0.2, 0.7, 1.25),
            MembershipFunction::bell(0.0, 1.0, 40.0),
            MembershipFunction::gaussian(0.1, 0.3),
            MembershipFunction::triangle(-1.0, 0.0, 0.5),
        ];
        let mut rnd = crate::fuzzy::test_support::uniform(0xa54f_f53a_5f1d_36f1);
        let mut integer_bells = 0;
        for mf in shapes.into_iter().map(|s| s.expect("valid")) {
            let compiled = CompiledTerm::new(mf);
            integer_bells += usize::from(matches!(compiled, CompiledTerm::IntegerBell { .. }));
            for _ in 0..20_000 {
                let x = 6.0 * rnd() - 3.0;
                assert_eq!(compiled.degree(x).to_bits(), mf.degree(x).to_bits(), "{mf:?} at {x}");
            }
        }
        // 2 slope = 4, 1, 3, 64: integers; 2.5 and 80 are not (80 is past the 64 limit)
        assert_eq!(integer_bells, 4);
    }

    /// The compiled trapezoid against the branching one: equal to a few ulps on random
    /// trapezoids (triangles, vertical edges, shoulders, spikes) at random points, at every
    /// knot and just beside it.
    #[test]
    fn the_compiled_trapezoid_agrees_with_the_branching_one() {
        let mut rnd = crate::fuzzy::test_support::uniform(0x853c_49e6_748f_ea9b);
        let mut checked = 0;
        for case in 0..20_000 {
            let mut k = [0.0; 4];
            for x in &mut k {
                *x = -2.0 + 4.0 * rnd();
            }
            k.sort_by(f64::total_cmp);
            match case % 7 {
                0 => k[1] = k[0],
                1 => k[2] = k[3],
                2 => k[2] = k[1],
                3 => (k[0], k[1]) = (f64::NEG_INFINITY, f64::NEG_INFINITY),
                4 => (k[2], k[3]) = (f64::INFINITY, f64::INFINITY),
                5 => k = [k[0]; 4],
                _ => {}
            }
            let ramps = Ramps::new(k).unwrap_or_else(|| panic!("{k:?} not compiled"));
            let mut at = |x: f64| {
                let (want, got) = (trapezoid_degree(k[0], k[1], k[2], k[3], x), ramps.degree(x));
                assert!(
                    (want - got).abs() <= 4.0 * f64::EPSILON,
                    "{k:?} at {x}: {want} vs {got}"
                );
                checked += 1;
            };
            for _ in 0..8 {
                at(-3.0 + 6.0 * rnd());
            }
            for &x in k.iter().filter(|x| x.is_finite()) {
                at(x);
                at(x.next_down());
                at(x.next_up());
            }
        }
        assert!(checked > 200_000, "{checked}");
        // a sloped edge out to infinity stays with the branching form
        assert!(Ramps::new([f64::NEG_INFINITY, 0.0, 1.0, 2.0]).is_none());
    }
}
