//! Centroid defuzzification of a Mamdani aggregate `mu(y) = max_j min(h_j, mu_j(y))` over the
//! output universe `[lo, hi]`.
//!
//! - [`exact_centroid`]: for piecewise-linear output terms. Between consecutive points of
//!   {term breakpoints, clip points `mu_j(y) = h_j`} every clipped term is one straight line,
//!   and the aggregate is the upper envelope of those lines, whose kinks (the intersections of
//!   two clipped sets) are found by a sweep. Each straight piece is integrated in closed form,
//!   so the result is exact up to floating-point rounding. [`ExactCentroid`] is its compiled
//!   form; where the terms that fired do not overlap (the QRC spring model's three
//!   consequents never do) it integrates each clipped term in closed form instead of
//!   sweeping, which agrees to rounding.
//! - [`grid_centroid`]: the midpoint rule on `n` equal intervals (the same rule as fuzzylite's
//!   `Centroid`), for smooth terms; its error is bounded by [`grid_error_bound`].
//!
//! Both return `None` when the aggregate has zero area (no rule fired).

use super::membership::{MembershipFunction, closed_form_edges};

/// The largest number of output terms of a Mamdani system (stack buffers in the hot path).
pub const MAX_OUTPUT_TERMS: usize = 32;
const MAX_POINTS: usize = 2 + MAX_OUTPUT_TERMS * 6;

/// Area and first moment (about `origin`) of the straight segment from `(s, fs)` to `(t, ft)`.
#[inline(always)]
fn segment(s: f64, t: f64, fs: f64, ft: f64, origin: f64, area: &mut f64, moment: &mut f64) {
    let w = t - s;
    let us = s - origin;
    let ut = t - origin;
    *area += 0.5 * w * (fs + ft);
    *moment += w / 6.0 * (fs * (2.0 * us + ut) + ft * (us + 2.0 * ut));
}

/// The clipped term `min(h, mu)` on `[p, q]`, on which it is one straight line: its values at
/// `p` and `q` (the piece containing the midpoint decides, so vertical edges are exact).
#[inline(always)]
fn clipped_line(k: &[f64; 4], h: f64, p: f64, q: f64) -> (f64, f64) {
    let [a, b, c, d] = *k;
    let m = 0.5 * (p + q);
    let (vp, vq) = if m < a || m > d {
        (0.0, 0.0)
    } else if m < b {
        ((p - a) / (b - a), (q - a) / (b - a))
    } else if m <= c {
        (1.0, 1.0)
    } else {
        ((d - p) / (d - c), (d - q) / (d - c))
    };
    if 0.5 * (vp + vq) >= h { (h, h) } else { (vp, vq) }
}

/// Where the clipped term `min(h, mu)` of knots `[a, b, c, d]` meets its clip height `h < 1`:
/// on the rising and on the falling edge, each only where that edge is not vertical.
#[inline(always)]
fn clip_points(k: &[f64; 4], h: f64) -> [(bool, f64); 2] {
    let [a, b, c, d] = *k;
    [(b > a, a + h * (b - a)), (d > c, d - h * (d - c))]
}

/// Exact centroid of the clipped, max-aggregated piecewise-linear terms `knots[j] = [a, b, c,
/// d]` (see [`MembershipFunction::Trapezoid`]) with clip heights `heights[j]` over `[lo, hi]`.
/// `knots.len() == heights.len() <= MAX_OUTPUT_TERMS`. No allocation.
///
/// This is the reference form: it gathers and sorts every breakpoint on each call. The hot
/// path uses [`ExactCentroid`], compiled once per rule base: its sweep gives the same bits,
/// its closed form for terms that do not overlap agrees to rounding.
pub fn exact_centroid(knots: &[[f64; 4]], heights: &[f64], lo: f64, hi: f64) -> Option<f64> {
    let mut active = [0usize; MAX_OUTPUT_TERMS];
    let mut n_active = 0;
    let mut points = [0.0f64; MAX_POINTS];
    points[0] = lo;
    points[1] = hi;
    let mut n = 2;
    let mut push = |x: f64, points: &mut [f64; MAX_POINTS]| {
        if x > lo && x < hi && n < MAX_POINTS {
            points[n] = x;
            n += 1;
        }
    };
    for (j, (k, &h)) in knots.iter().zip(heights).take(MAX_OUTPUT_TERMS).enumerate() {
        if h.is_nan() || h <= 0.0 {
            continue;
        }
        active[n_active] = j;
        n_active += 1;
        for &x in k {
            push(x, &mut points);
        }
        if h < 1.0 {
            for (edge, x) in clip_points(k, h) {
                if edge {
                    push(x, &mut points);
                }
            }
        }
    }
    if n_active == 0 {
        return None;
    }
    let points = &mut points[..n];
    points.sort_unstable_by(f64::total_cmp);
    let origin = 0.5 * (lo + hi);
    let (area, moment) = integrate::<MAX_OUTPUT_TERMS>(points, knots, heights, &active[..n_active], origin);
    if area > 0.0 { Some(origin + moment / area) } else { None }
}

/// Area and moment about `origin` of the aggregate on the ascending `points` (consecutive
/// equal points are skipped), with `active` the terms whose clip height is positive. `M`
/// bounds `active.len()`.
#[inline(always)]
fn integrate<const M: usize>(
    points: &[f64],
    knots: &[[f64; 4]],
    heights: &[f64],
    active: &[usize],
    origin: f64,
) -> (f64, f64) {
    let n_active = active.len().min(M);
    let mut area = 0.0;
    let mut moment = 0.0;
    let mut vp = [0.0f64; M];
    let mut slope = [0.0f64; M];
    for w in points.windows(2) {
        let (p, q) = (w[0], w[1]);
        if q <= p {
            continue;
        }
        if n_active == 1 {
            let j = active[0];
            let (fp, fq) = clipped_line(&knots[j], heights[j], p, q);
            segment(p, q, fp, fq, origin, &mut area, &mut moment);
            continue;
        }
        for (i, &j) in active[..n_active].iter().enumerate() {
            let (fp, fq) = clipped_line(&knots[j], heights[j], p, q);
            vp[i] = fp;
            slope[i] = (fq - fp) / (q - p);
        }
        // Upper envelope of the lines on [p, q]: start with the highest at p (the steeper one
        // on a tie), then repeatedly switch to the first steeper line that overtakes it.
        let line = |i: usize, x: f64| vp[i] + slope[i] * (x - p);
        let mut cur = 0;
        for i in 1..n_active {
            if vp[i] > vp[cur] || (vp[i] == vp[cur] && slope[i] > slope[cur]) {
                cur = i;
            }
        }
        let mut s = p;
        loop {
            let mut next: Option<(usize, f64)> = None;
            for i in 0..n_active {
                if slope[i] > slope[cur] {
                    let t = (s + (line(cur, s) - line(i, s)) / (slope[i] - slope[cur])).max(s);
                    if t < q && next.is_none_or(|(_, tn)| t < tn) {
                        next = Some((i, t));
                    }
                }
            }
            match next {
                Some((i, t)) => {
                    segment(s, t, line(cur, s), line(cur, t), origin, &mut area, &mut moment);
                    cur = i;
                    s = t;
                }
                None => {
                    segment(s, q, line(cur, s), line(cur, q), origin, &mut area, &mut moment);
                    break;
                }
            }
        }
    }
    (area, moment)
}

/// Points buffer of the small form of [`ExactCentroid`] (most rule bases fit).
const SMALL_POINTS: usize = 48;
/// Output terms of the small form.
const SMALL_TERMS: usize = 16;

/// The exact centroid of [`exact_centroid`] for one fixed set of output terms, with the
/// parts that do not depend on the clip heights done once at load: the terms' breakpoints
/// inside the universe are sorted and de-duplicated, each tagged with the terms it belongs to.
/// A call then keeps the breakpoints of the terms that fired (already in order), sorts only
/// the few clip points and merges them in. The merged list holds the same distinct values in
/// the same order as the reference's full sort (`f64::total_cmp`), and the integration is
/// the same code, so the sweep is bit for bit the reference's (unit test below). When the
/// terms that fired overlap pairwise in at most a point, [`Self::centroid`] skips the sweep
/// for the closed form of [`separate_terms`] (the spring model's evaluation went from about
/// 200 to 110 ns with it, `cargo bench -p controller-rt --bench fuzzy`).
#[derive(Debug, Clone)]
pub(crate) struct ExactCentroid {
    knots: Vec<[f64; 4]>,
    lo: f64,
    hi: f64,
    /// Distinct breakpoints strictly inside `(lo, hi)`, ascending by `total_cmp`, with the
    /// bit mask of the terms having each.
    breakpoints: Vec<(f64, u32)>,
    /// Whether the terms and their points fit the small stack buffers (decided at load).
    small: bool,
    /// For each term, the terms whose supports overlap its own inside `(lo, hi)` (bit mask),
    /// or `u32::MAX` if its knots do not allow the closed form of [`separate_terms`].
    overlaps: Vec<u32>,
    /// For each term, the coefficients of its clipped area and moment as polynomials of the
    /// clip height ([`ClipPolynomial`]); used only for the terms of `inside`.
    polynomials: Vec<ClipPolynomial>,
    /// The terms whose whole support lies in `[lo, hi]` (bit mask): no piece of theirs is cut
    /// by the universe, so [`ClipPolynomial`] holds for them.
    inside: u32,
}

/// How [`ExactCentroid::centroid`] integrates one aggregate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Method {
    /// No term fired: no area.
    NothingFired,
    /// The terms that fired (this mask) do not overlap and lie inside the universe: the sum
    /// of their [`ClipPolynomial`]s.
    Polynomials(u32),
    /// They do not overlap, and some reaches past the universe: [`separate_terms`].
    Pieces,
    /// Two of them overlap: the breakpoint sweep.
    Sweep,
}

/// Area and first moment (about the universe's midpoint `o`) of the trapezoid `[a, b, c, d]`
/// clipped at height `h` in `(0, 1]`, as polynomials of `h`, for a term lying inside the
/// universe. With `A = a - o`, `D = d - o`, `p = b - a`, `q = d - c` (the rising piece from `a`
/// to `a + h p`, the plateau at `h`, the falling piece from `d - h q` to `d`):
///
/// - area `= h (D - A) - h^2 (p + q) / 2`;
/// - moment `= h (D^2 - A^2) / 2 - h^2 (p A + q D) / 2 + h^3 (q^2 - p^2) / 6`.
///
/// The coefficients are taken at load, so a fired term costs five multiply-adds. The values
/// agree with the pieces of [`separate_terms`] to rounding.
#[derive(Debug, Clone, Copy, Default)]
struct ClipPolynomial {
    area: [f64; 2],
    moment: [f64; 3],
}

impl ClipPolynomial {
    fn new(k: &[f64; 4], origin: f64) -> Self {
        let [a, b, c, d] = *k;
        let (big_a, big_d, p, q) = (a - origin, d - origin, b - a, d - c);
        Self {
            area: [d - a, -0.5 * (p + q)],
            moment: [
                0.5 * (big_d * big_d - big_a * big_a),
                -0.5 * (p * big_a + q * big_d),
                (q * q - p * p) / 6.0,
            ],
        }
    }

    /// `(area, moment)` at clip height `h`.
    #[inline(always)]
    fn at(&self, h: f64) -> (f64, f64) {
        let [a1, a2] = self.area;
        let [m1, m2, m3] = self.moment;
        (h * (a1 + h * a2), h * (m1 + h * (m2 + h * m3)))
    }
}

impl ExactCentroid {
    /// `knots.len() <= MAX_OUTPUT_TERMS` (checked by the caller at load).
    pub(crate) fn new(knots: &[[f64; 4]], lo: f64, hi: f64) -> Self {
        let mut all: Vec<(f64, u32)> = Vec::new();
        for (j, k) in knots.iter().enumerate().take(MAX_OUTPUT_TERMS) {
            for &x in k {
                if x > lo && x < hi {
                    all.push((x, 1u32 << j));
                }
            }
        }
        all.sort_by(|p, q| p.0.total_cmp(&q.0));
        let mut breakpoints: Vec<(f64, u32)> = Vec::with_capacity(all.len());
        for (x, mask) in all {
            match breakpoints.last_mut() {
                Some(last) if last.0.to_bits() == x.to_bits() => last.1 |= mask,
                _ => breakpoints.push((x, mask)),
            }
        }
        let knots: Vec<[f64; 4]> = knots.iter().take(MAX_OUTPUT_TERMS).copied().collect();
        let small = knots.len() <= SMALL_TERMS && 2 + breakpoints.len() + 2 * knots.len() <= SMALL_POINTS;
        let overlaps = knots
            .iter()
            .enumerate()
            .map(|(j, kj)| {
                if !closed_form_edges(kj) {
                    return u32::MAX;
                }
                knots.iter().enumerate().fold(0u32, |mask, (i, ki)| {
                    let overlap = i != j && ki[0].max(kj[0]).max(lo) < ki[3].min(kj[3]).min(hi);
                    if overlap { mask | 1 << i } else { mask }
                })
            })
            .collect();
        let origin = 0.5 * (lo + hi);
        let polynomials = knots.iter().map(|k| ClipPolynomial::new(k, origin)).collect();
        // (the universe is finite, so a support within it is too)
        let inside = knots.iter().enumerate().fold(0u32, |mask, (j, k)| {
            let within = closed_form_edges(k) && lo <= k[0] && k[3] <= hi;
            if within { mask | 1 << j } else { mask }
        });
        Self {
            knots,
            lo,
            hi,
            breakpoints,
            small,
            overlaps,
            polynomials,
            inside,
        }
    }

    /// How [`Self::centroid`] integrates the aggregate of these heights.
    #[inline(always)]
    fn method(&self, heights: &[f64]) -> Method {
        let mut mask = 0u32;
        let mut clash = 0u32;
        for (j, (&h, &overlaps)) in heights.iter().zip(&self.overlaps).enumerate() {
            if h > 0.0 {
                mask |= 1 << j;
                clash |= overlaps;
            }
        }
        if mask == 0 {
            Method::NothingFired
        } else if clash & mask != 0 {
            Method::Sweep
        } else if mask & !self.inside == 0 {
            Method::Polynomials(mask)
        } else {
            Method::Pieces
        }
    }

    /// The centroid of separated terms that all lie inside the universe (`mask`, not empty):
    /// the sum of their [`ClipPolynomial`]s.
    #[inline(always)]
    fn polynomial_centroid(&self, heights: &[f64], mask: u32) -> Option<f64> {
        let mut area = 0.0;
        let mut moment = 0.0;
        let mut rest = mask;
        while rest != 0 {
            let j = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            let (a, m) = self.polynomials[j].at(heights[j].min(1.0));
            area += a;
            moment += m;
        }
        if area > 0.0 {
            Some(0.5 * (self.lo + self.hi) + moment / area)
        } else {
            None
        }
    }

    /// The centroid for clip heights `heights` (one per term), or `None` for zero area.
    ///
    /// When no two of the terms that fired overlap (their supports meet in at most a point),
    /// the aggregate is the sum of the clipped terms and each is integrated in closed form:
    /// by its [`ClipPolynomial`] if it lies inside the universe, else piece by piece, cut to
    /// the universe ([`separate_terms`]). Otherwise the breakpoint sweep is used. The closed
    /// forms agree with the sweep to rounding (unit test below), not bit for bit.
    #[inline]
    pub(crate) fn centroid(&self, heights: &[f64]) -> Option<f64> {
        match self.method(heights) {
            Method::NothingFired => None,
            Method::Polynomials(mask) => self.polynomial_centroid(heights, mask),
            Method::Pieces => separate_terms(&self.knots, heights, self.lo, self.hi),
            Method::Sweep => self.sweep(heights),
        }
    }

    /// The breakpoint sweep, bit for bit [`exact_centroid`].
    #[inline]
    fn sweep(&self, heights: &[f64]) -> Option<f64> {
        if self.small {
            self.centroid_in::<SMALL_POINTS, SMALL_TERMS>(heights)
        } else {
            self.centroid_in::<MAX_POINTS, MAX_OUTPUT_TERMS>(heights)
        }
    }

    /// `N` bounds the number of points, `M` the number of terms.
    #[inline(always)]
    fn centroid_in<const N: usize, const M: usize>(&self, heights: &[f64]) -> Option<f64> {
        let (lo, hi) = (self.lo, self.hi);
        let mut active = [0usize; M];
        let mut n_active = 0;
        let mut mask = 0u32;
        let mut clips = [0.0f64; N];
        let mut n_clips = 0;
        for (j, (k, &h)) in self.knots.iter().zip(heights).take(M).enumerate() {
            if h.is_nan() || h <= 0.0 {
                continue;
            }
            active[n_active] = j;
            n_active += 1;
            mask |= 1 << j;
            if h < 1.0 {
                for (edge, x) in clip_points(k, h) {
                    if edge && x > lo && x < hi && n_clips < N {
                        // insertion into the ascending clip list
                        let mut i = n_clips;
                        while i > 0 && clips[i - 1].total_cmp(&x).is_gt() {
                            clips[i] = clips[i - 1];
                            i -= 1;
                        }
                        clips[i] = x;
                        n_clips += 1;
                    }
                }
            }
        }
        if n_active == 0 {
            return None;
        }
        let mut points = [0.0f64; N];
        points[0] = lo;
        let mut n = 1;
        let mut c = 0;
        for &(x, owners) in &self.breakpoints {
            if owners & mask == 0 {
                continue;
            }
            while c < n_clips && clips[c].total_cmp(&x).is_lt() && n < N - 1 {
                points[n] = clips[c];
                n += 1;
                c += 1;
            }
            if n < N - 1 {
                points[n] = x;
                n += 1;
            }
        }
        while c < n_clips && n < N - 1 {
            points[n] = clips[c];
            n += 1;
            c += 1;
        }
        points[n] = hi;
        n += 1;
        let origin = 0.5 * (lo + hi);
        let (area, moment) = integrate::<M>(&points[..n], &self.knots, heights, &active[..n_active], origin);
        if area > 0.0 { Some(origin + moment / area) } else { None }
    }
}

/// The centroid of the sum of the clipped terms `min(h_j, mu_j)` on `[lo, hi]`, for terms that
/// fired and overlap pairwise in at most a point (so that the max-aggregate is their sum).
/// Each clipped term is three straight pieces, rising from `a` to the clip point `x_a`, flat
/// at `h` to `x_d`, falling to `d`; each piece is cut to `[lo, hi]` and integrated in closed
/// form. The sums are kept as `2 x area` and `6 x moment` (the factors of [`segment`]), so
/// that the only division is the last one.
#[inline(always)]
fn separate_terms(knots: &[[f64; 4]], heights: &[f64], lo: f64, hi: f64) -> Option<f64> {
    let origin = 0.5 * (lo + hi);
    let mut area2 = 0.0;
    let mut moment6 = 0.0;
    // The straight piece from (s, fs) to (t, ft), cut to [lo, hi].
    let mut piece = |s: f64, t: f64, fs: f64, ft: f64| {
        let (p, q) = (s.max(lo), t.min(hi));
        if q > p {
            let at = |x: f64| {
                if fs == ft {
                    fs
                } else {
                    fs + (ft - fs) * ((x - s) / (t - s))
                }
            };
            let fp = if p == s { fs } else { at(p) };
            let fq = if q == t { ft } else { at(q) };
            let (w, up, uq) = (q - p, p - origin, q - origin);
            area2 += w * (fp + fq);
            moment6 += w * (fp * (2.0 * up + uq) + fq * (up + 2.0 * uq));
        }
    };
    for (k, &h) in knots.iter().zip(heights) {
        if h.is_nan() || h <= 0.0 {
            continue;
        }
        let h = h.min(1.0);
        let [a, b, c, d] = *k;
        let xa = if b > a { a + h * (b - a) } else { b };
        let xd = if d > c { d - h * (d - c) } else { c };
        piece(a, xa, 0.0, h);
        piece(xa, xd, h, h);
        piece(xd, d, h, 0.0);
    }
    if area2 > 0.0 {
        Some(origin + moment6 / (3.0 * area2))
    } else {
        None
    }
}

/// Midpoint-rule centroid on `intervals` equal cells of `[lo, hi]`, and the area it found
/// (the `D_h` of [`grid_error_bound`]); `None` when no term has a positive height (no
/// rule fired), without sweeping the grid. No allocation.
pub fn grid_centroid(
    terms: &[MembershipFunction],
    heights: &[f64],
    lo: f64,
    hi: f64,
    intervals: usize,
) -> Option<(f64, f64)> {
    // Every cell would take only the terms of positive height: with none, the area is 0.
    if !heights.iter().any(|&ht| ht > 0.0) {
        return None;
    }
    let h = (hi - lo) / intervals as f64;
    let origin = 0.5 * (lo + hi);
    let mut area = 0.0;
    let mut moment = 0.0;
    for k in 0..intervals {
        let y = lo + (k as f64 + 0.5) * h;
        let mut mu = 0.0f64;
        for (t, &ht) in terms.iter().zip(heights) {
            if ht > 0.0 {
                mu = mu.max(t.degree(y).min(ht));
            }
        }
        area += mu;
        moment += (y - origin) * mu;
    }
    if area > 0.0 {
        Some((origin + moment / area, area * h))
    } else {
        None
    }
}

/// A guaranteed bound on `|grid centroid - exact centroid|` for the midpoint rule with
/// `intervals` cells on `[lo, hi]`, given the largest slope `max_slope` of the output terms,
/// the number `jumps` of vertical edges among them and the grid's own area `area_h`:
///
/// `((hi - lo) h (2 R L + 1) / 4 + J h (2 R + h)) / D_h`, with `h = (hi - lo) / n`,
/// `R = (hi - lo) / 2`, `L = max_slope`, `J = jumps`, `D_h = area_h`.
///
/// Derivation: the aggregate is `L`-Lipschitz away from jumps, so on each cell the midpoint
/// rule errs by at most `L h^2 / 4` for the area and `(R L + 1) h^2 / 4` for the moment
/// `(y - centre) mu`; a cell holding a jump errs by at most `h` and `h (R + h)`. With
/// `c_h - c = (N_h - N) / D_h - c (D_h - D) / D_h` and `|c - centre| <= R` the bound follows.
/// It is conservative (O(h)); the observed error is O(h^2) (see the tests).
pub fn grid_error_bound(lo: f64, hi: f64, intervals: usize, max_slope: f64, jumps: usize, area_h: f64) -> f64 {
    let width = hi - lo;
    let h = width / intervals as f64;
    let r = 0.5 * width;
    (width * h * (2.0 * r * max_slope + 1.0) / 4.0 + jumps as f64 * h * (2.0 * r + h)) / area_h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fuzzy::test_support::uniform;

    /// `n` clip heights, exactly 0 and exactly 1 drawn often.
    fn heights(rnd: &mut impl FnMut() -> f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| match (rnd() * 5.0) as usize {
                0 => 0.0,
                1 => 1.0,
                _ => rnd(),
            })
            .collect()
    }

    /// Both `None`, or both within `1e-12 (hi - lo)`.
    fn assert_close(want: Option<f64>, got: Option<f64>, width: f64, case: &dyn Fn() -> String) {
        match (want, got) {
            (Some(w), Some(g)) => assert!((w - g).abs() <= 1e-12 * width, "{}: {w} vs {g}", case()),
            (None, None) => {}
            (w, g) => panic!("{}: {w:?} vs {g:?}", case()),
        }
    }

    /// The compiled sweep against the reference on random terms and heights, bit for bit (and
    /// the dispatching `centroid` to rounding);
    /// heights of exactly 0, 1 and shared breakpoints (a term's foot on another's peak, the
    /// universe edges) are drawn often, as they are where the point lists could differ.
    #[test]
    fn the_compiled_centroid_is_bit_identical_to_the_reference() {
        let mut rnd = uniform(0x9e37_79b9_7f4a_7c15);
        let grid = [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0];
        let mut fired = 0;
        for case in 0..20_000 {
            let n_terms = 1 + (case % 20);
            let (lo, hi) = (-1.0, 1.0);
            let mut knots = Vec::new();
            for _ in 0..n_terms {
                let mut k = [0.0; 4];
                for x in &mut k {
                    *x = if rnd() < 0.6 {
                        grid[(rnd() * grid.len() as f64) as usize % grid.len()]
                    } else {
                        -1.3 + 2.6 * rnd()
                    };
                }
                k.sort_by(f64::total_cmp);
                if rnd() < 0.1 {
                    k[0] = f64::NEG_INFINITY;
                    k[1] = f64::NEG_INFINITY;
                } else if rnd() < 0.1 {
                    k[2] = f64::INFINITY;
                    k[3] = f64::INFINITY;
                }
                if k[0] == k[3] {
                    k[3] = k[0] + 0.1;
                }
                knots.push(k);
            }
            let compiled = ExactCentroid::new(&knots, lo, hi);
            for _ in 0..5 {
                let heights = heights(&mut rnd, n_terms);
                let want = exact_centroid(&knots, &heights, lo, hi);
                let got = compiled.sweep(&heights);
                assert_eq!(
                    want.map(f64::to_bits),
                    got.map(f64::to_bits),
                    "{knots:?} {heights:?}: {want:?} vs {got:?}"
                );
                let case = || format!("{knots:?} {heights:?}");
                assert_close(want, compiled.centroid(&heights), hi - lo, &case);
                fired += usize::from(want.is_some());
            }
        }
        assert!(fired > 50_000, "{fired}");
    }

    /// Terms that fired and do not overlap take a closed form (the polynomials where every
    /// fired term lies inside the universe, the cut pieces otherwise); it agrees with the
    /// reference sweep to rounding (relative 1e-12 of the universe), on random separated
    /// terms (vertical edges, shoulders, terms reaching past the universe and touching
    /// neighbours included) and random heights.
    #[test]
    fn the_closed_form_for_separated_terms_agrees_with_the_sweep() {
        let mut rnd = uniform(0x2545_f491_4f6c_dd1d);
        let (lo, hi) = (-1.0, 1.0);
        let mut closed = 0;
        let mut polynomial = 0;
        for case in 0..20_000 {
            let n_terms = 1 + case % 6;
            // n_terms separated supports: cut points in [-1.4, 1.4], shared ends now and then
            let mut cuts: Vec<f64> = (0..2 * n_terms).map(|_| -1.4 + 2.8 * rnd()).collect();
            cuts.sort_by(f64::total_cmp);
            let mut knots = Vec::new();
            for t in 0..n_terms {
                let (a, mut d) = (cuts[2 * t], cuts[2 * t + 1]);
                if t + 1 < n_terms && rnd() < 0.2 {
                    d = cuts[2 * t + 2]; // touches the next term's foot
                }
                let mut inner = [a + (d - a) * rnd(), a + (d - a) * rnd()];
                inner.sort_by(f64::total_cmp);
                let mut k = [a, inner[0], inner[1], d];
                match (rnd() * 6.0) as usize {
                    0 => k[1] = a,
                    1 => k[2] = d,
                    2 if t == 0 => (k[0], k[1]) = (f64::NEG_INFINITY, f64::NEG_INFINITY),
                    3 if t + 1 == n_terms => (k[2], k[3]) = (f64::INFINITY, f64::INFINITY),
                    _ => {}
                }
                knots.push(k);
            }
            let compiled = ExactCentroid::new(&knots, lo, hi);
            // every term eligible and none overlapping: each call takes the closed form
            assert!(
                compiled.overlaps.iter().all(|&m| m == 0),
                "{knots:?}: {:?}",
                compiled.overlaps
            );
            for _ in 0..5 {
                let heights = heights(&mut rnd, n_terms);
                let want = exact_centroid(&knots, &heights, lo, hi);
                let case = || format!("{knots:?} {heights:?}");
                assert_close(want, compiled.centroid(&heights), hi - lo, &case);
                closed += usize::from(want.is_some());
                polynomial += usize::from(matches!(compiled.method(&heights), Method::Polynomials(_)));
            }
        }
        assert!(closed > 50_000, "{closed}");
        // both closed forms are exercised: terms inside the universe, and terms cut by it
        assert!(
            polynomial > 10_000 && closed - polynomial > 10_000,
            "{polynomial} of {closed}"
        );
    }
}
