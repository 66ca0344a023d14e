//! Periodic cubic splines over several channels sharing one set of knots: the angle
//! interpolation of the time-varying mesh tables (issue: mesh characteristics over one
//! mesh cycle must be exact at the table's nodes and C1 across the wrap of the cycle).
//!
//! Why written here: the spline crates on crates.io (`splines`, `bspline`, `enterpolation`)
//! have no periodic end condition, and none evaluates many channels against one knot
//! search, which is what makes the stepping loop cheap (one interval lookup, then a
//! fixed four-weight sum per channel). The construction is the textbook one (de Boor,
//! *A Practical Guide to Splines*, ch. IV): second derivatives M_i from the cyclic
//! tridiagonal system
//!   h_{i−1}·M_{i−1} + 2(h_{i−1} + h_i)·M_i + h_i·M_{i+1}
//!     = 6·((y_{i+1} − y_i)/h_i − (y_i − y_{i−1})/h_{i−1})   (indices mod n),
//! solved once per table by LU (n is at most a few hundred), which gives a C2 curve.
//! Blending two splines on the same knots with weights (1 − w, w) is again the spline of
//! the blended data (the construction is linear in y), which is how torque
//! interpolation stays exact and allocation-free.

use nalgebra::DMatrix;

/// Channels × knots of a periodic cubic spline.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicSpline {
    /// Number of channels C.
    pub channels: usize,
    /// Node values, knot-major: y[i·C + c].
    y: Vec<f64>,
    /// Second derivatives at the nodes, same layout.
    m: Vec<f64>,
}

/// Knots of a periodic grid: strictly increasing, spanning less than one period.
#[derive(Debug, Clone, PartialEq)]
pub struct Knots {
    x: Vec<f64>,
    period: f64,
    /// Some(h) when the knots are uniform (to 1e-12 of h): direct interval index.
    uniform: Option<f64>,
}

impl Knots {
    /// `x` strictly increasing with x[n−1] − x[0] < period; at least 4 knots (checked by
    /// the importer; a violation here is a programming error and returns None).
    pub fn new(x: Vec<f64>, period: f64) -> Option<Knots> {
        let n = x.len();
        let increasing = x.windows(2).all(|w| w[1] > w[0]);
        if n < 4 || !(period > 0.0 && period.is_finite() && increasing && x[n - 1] - x[0] < period) {
            return None;
        }
        let h = period / n as f64;
        let uniform = x.iter().enumerate().all(|(i, &xi)| (xi - x[0] - i as f64 * h).abs() <= 1e-12 * h).then_some(h);
        Some(Knots { x, period, uniform })
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    pub fn period(&self) -> f64 {
        self.period
    }
    pub fn nodes(&self) -> &[f64] {
        &self.x
    }

    /// Width of interval i (the last wraps to the first knot plus a period).
    #[inline]
    fn h(&self, i: usize) -> f64 {
        let n = self.x.len();
        if i + 1 < n {
            self.x[i + 1] - self.x[i]
        } else {
            self.x[0] + self.period - self.x[n - 1]
        }
    }

    /// (interval, local coordinate t ∈ [0, 1), width) of abscissa `x` (any real: wrapped).
    #[inline]
    pub fn locate(&self, x: f64) -> (usize, f64, f64) {
        let n = self.x.len();
        let mut u = (x - self.x[0]).rem_euclid(self.period);
        if u >= self.period {
            u = 0.0;
        }
        let i = match self.uniform {
            Some(h) => ((u / h) as usize).min(n - 1),
            None => {
                let xa = self.x[0] + u;
                self.x.partition_point(|&k| k <= xa).saturating_sub(1)
            }
        };
        let h = self.h(i);
        let t = ((self.x[0] + u - self.x[i]) / h).clamp(0.0, 1.0);
        (i, t, h)
    }
}

/// Value and first derivative (per unit of the abscissa) of one channel.
pub type ValueSlope = (f64, f64);

impl PeriodicSpline {
    /// The interpolating periodic spline of `values` (knot-major, `channels` per knot).
    pub fn new(knots: &Knots, channels: usize, values: Vec<f64>) -> PeriodicSpline {
        let n = knots.len();
        assert_eq!(values.len(), n * channels, "spline data size");
        let mut a = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            let hp = knots.h((i + n - 1) % n);
            let hi = knots.h(i);
            a[(i, (i + n - 1) % n)] += hp;
            a[(i, i)] += 2.0 * (hp + hi);
            a[(i, (i + 1) % n)] += hi;
        }
        let lu = a.lu();
        let mut rhs = DMatrix::<f64>::zeros(n, channels);
        for i in 0..n {
            let (ip, inx) = ((i + n - 1) % n, (i + 1) % n);
            let (hp, hi) = (knots.h(ip), knots.h(i));
            for c in 0..channels {
                let (y0, y1, y2) = (values[ip * channels + c], values[i * channels + c], values[inx * channels + c]);
                rhs[(i, c)] = 6.0 * ((y2 - y1) / hi - (y1 - y0) / hp);
            }
        }
        // The cyclic matrix is strictly diagonally dominant, hence never singular.
        let sol = lu.solve(&rhs).unwrap_or_else(|| DMatrix::zeros(n, channels));
        let mut m = vec![0.0; n * channels];
        for i in 0..n {
            for c in 0..channels {
                m[i * channels + c] = sol[(i, c)];
            }
        }
        PeriodicSpline { channels, y: values, m }
    }

    /// Node value of channel c at knot i.
    pub fn node(&self, i: usize, c: usize) -> f64 {
        self.y[i * self.channels + c]
    }

    /// Overwrite self with (1 − w)·a + w·b (same knots and channel count). No allocation.
    pub fn blend_from(&mut self, a: &PeriodicSpline, b: &PeriodicSpline, w: f64) {
        for (o, (p, q)) in self.y.iter_mut().zip(a.y.iter().zip(&b.y)) {
            *o = p + w * (q - p);
        }
        for (o, (p, q)) in self.m.iter_mut().zip(a.m.iter().zip(&b.m)) {
            *o = p + w * (q - p);
        }
    }

    /// Channels `first..first + out.len()` at located position `loc` (from
    /// [`Knots::locate`]) into `out` as (value, slope).
    #[inline]
    pub fn eval_into(&self, knots: &Knots, loc: (usize, f64, f64), first: usize, out: &mut [ValueSlope]) {
        let (i, t, h) = loc;
        let j = if i + 1 < knots.len() { i + 1 } else { 0 };
        let c = self.channels;
        let s = 1.0 - t;
        let h6 = h * h / 6.0;
        let (wa, wb) = (h6 * (s * s * s - s), h6 * (t * t * t - t));
        let (da, db) = (-(3.0 * s * s - 1.0) * h / 6.0, (3.0 * t * t - 1.0) * h / 6.0);
        let (yi, yj, mi, mj) = (&self.y[i * c..], &self.y[j * c..], &self.m[i * c..], &self.m[j * c..]);
        for (k, o) in out.iter_mut().enumerate() {
            let ch = first + k;
            let (y0, y1, m0, m1) = (yi[ch], yj[ch], mi[ch], mj[ch]);
            *o = (s * y0 + t * y1 + wa * m0 + wb * m1, (y1 - y0) / h + da * m0 + db * m1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn grid(n: usize, jitter: f64) -> Knots {
        let x =
            (0..n).map(|i| 0.3 + TAU * (i as f64 + jitter * ((i * 7 % 5) as f64 - 2.0) / 10.0) / n as f64).collect();
        Knots::new(x, TAU).unwrap()
    }

    fn eval(s: &PeriodicSpline, k: &Knots, x: f64, c: usize) -> ValueSlope {
        let mut o = [(0.0, 0.0)];
        s.eval_into(k, k.locate(x), c, &mut o);
        o[0]
    }

    #[test]
    fn exact_at_nodes_and_c1_across_the_wrap() {
        for jitter in [0.0, 1.0] {
            let k = grid(64, jitter);
            let f = |x: f64| (x.sin() + 0.3 * (3.0 * x).cos(), 1e-6 * (2.0 * x).sin() + 5.0);
            let vals: Vec<f64> = k.nodes().iter().flat_map(|&x| [f(x).0, f(x).1]).collect();
            let s = PeriodicSpline::new(&k, 2, vals);
            for (i, &x) in k.nodes().iter().enumerate() {
                assert_eq!(eval(&s, &k, x, 0).0, s.node(i, 0));
                assert!((eval(&s, &k, x, 1).0 - f(x).1).abs() <= 1e-15 * 5.0);
                // The same node one period later.
                assert!((eval(&s, &k, x + TAU, 0).0 - f(x).0).abs() < 1e-13);
            }
            // Value and slope continuous across the wrap (last interval → first knot).
            let x0 = k.nodes()[0];
            for c in 0..2 {
                let (l, r) = (eval(&s, &k, x0 - 1e-11, c), eval(&s, &k, x0 + 1e-11, c));
                let scale = if c == 0 { 1.0 } else { 1e-6 };
                assert!((l.0 - r.0).abs() < 1e-9 * scale, "value jump {l:?} {r:?}");
                assert!((l.1 - r.1).abs() < 1e-7 * scale, "slope jump {l:?} {r:?}");
            }
            // Accuracy and slope between nodes.
            for q in 0..200 {
                let x = 0.01 + q as f64 * 0.0317;
                let (v, d) = eval(&s, &k, x, 0);
                assert!((v - f(x).0).abs() < 1e-4, "{x}: {v} vs {}", f(x).0);
                assert!((d - (x.cos() - 0.9 * (3.0 * x).sin())).abs() < 2e-3);
            }
        }
    }

    #[test]
    fn constant_data_is_reproduced_and_blend_is_the_spline_of_the_blend() {
        let k = grid(16, 1.0);
        let s = PeriodicSpline::new(&k, 1, vec![0.123456789; 16]);
        for q in 0..100 {
            let (v, d) = eval(&s, &k, q as f64 * 0.1, 0);
            assert!((v - 0.123456789).abs() < 1e-16 && d.abs() < 1e-14);
        }
        let a = PeriodicSpline::new(&k, 1, (0..16).map(|i| (i as f64).sin()).collect());
        let b = PeriodicSpline::new(&k, 1, (0..16).map(|i| (i as f64 * 0.5).cos()).collect());
        let mut mix = a.clone();
        mix.blend_from(&a, &b, 0.3);
        let direct = PeriodicSpline::new(
            &k,
            1,
            (0..16).map(|i| 0.7 * (i as f64).sin() + 0.3 * (i as f64 * 0.5).cos()).collect(),
        );
        for q in 0..100 {
            let x = q as f64 * 0.07;
            assert!((eval(&mix, &k, x, 0).0 - eval(&direct, &k, x, 0).0).abs() < 1e-13);
        }
    }

    #[test]
    fn bad_knots_are_refused() {
        assert!(Knots::new(vec![0.0, 1.0, 1.0, 2.0], TAU).is_none());
        assert!(Knots::new(vec![0.0, 1.0, 2.0, 7.0], TAU).is_none());
        assert!(Knots::new(vec![0.0, 1.0, 2.0], TAU).is_none());
    }
}
