//! Order tracking on the model's own mesh phase: no tacho, no resampling.
//!
//! The model knows its mesh phase θ exactly (`Sample::mesh_phase`, 2π per mesh cycle,
//! unwrapped); the pinion shaft angle is θ / z1. The levels are taken over windows of
//! a whole number R of pinion revolutions (θ advancing by 2π z1 R), aligned to the
//! phase of the first sample, and within each the Fourier coefficient of shaft order o
//! (mesh order m is shaft order m·z1) is the integral over the phase,
//!
//! ```text
//! X_o = (2 / Θ) ∫_window x e^{−j o φ} dθ,   φ = θ / z1,  Θ = 2π z1 R,
//! ```
//!
//! evaluated as a sum over the samples with each weighted by the phase it spans to the
//! next (|θ(n+1) − θ(n)|). At constant speed with a whole number of samples per window
//! this is exactly the DFT bin of the window; under a speed ramp it stays an order
//! (not a frequency) analysis, which is what a run-up waterfall shows. Orders must
//! have a whole number of cycles in the window (o·R an integer), so they leak nothing.
//! A window is reported only if the phase crossed it from one edge to the other.

use super::SpecError;

/// Most orders one sensor reports.
pub const MAX_ORDERS: usize = 8;

/// Which orders to track.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OrderSpec {
    /// Mesh orders (1 = the mesh frequency).
    pub mesh_orders: Vec<f64>,
    /// Pinion shaft orders (1 = once per pinion revolution).
    pub shaft_orders: Vec<f64>,
    /// Pinion revolutions per window (≥ 1).
    pub window_revolutions: u32,
}

impl Default for OrderSpec {
    fn default() -> Self {
        OrderSpec { mesh_orders: vec![1.0, 2.0, 3.0], shaft_orders: vec![1.0], window_revolutions: 1 }
    }
}

impl OrderSpec {
    /// The orders in pinion shaft orders, mesh orders first.
    pub fn shaft_orders(&self, pinion_teeth: u32) -> Vec<f64> {
        self.mesh_orders.iter().map(|m| m * pinion_teeth as f64).chain(self.shaft_orders.iter().copied()).collect()
    }
    /// Orders or window out of range for a pinion of `pinion_teeth`, described for the
    /// user (the caller names the sensor).
    pub fn validate(&self, pinion_teeth: u32) -> Result<(), SpecError> {
        let all = self.shaft_orders(pinion_teeth);
        if all.len() > MAX_ORDERS {
            return Err(SpecError::TooManyOrders(all.len()));
        }
        if !(1..=1000).contains(&self.window_revolutions) {
            return Err(SpecError::WindowRevolutions(self.window_revolutions));
        }
        let r = self.window_revolutions as f64;
        for o in all {
            let cycles = o * r;
            if !(o.is_finite() && o > 0.0) || (cycles - cycles.round()).abs() > 1e-9 {
                return Err(SpecError::ShaftOrder { order: o, window_revolutions: self.window_revolutions });
            }
        }
        Ok(())
    }
}

/// The level of one order over the latest window.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct OrderLevel {
    /// The order in pinion shaft orders.
    pub shaft_order: f64,
    /// The same in mesh orders (shaft order / pinion teeth).
    pub mesh_order: f64,
    /// RMS of the order's sinusoid (amplitude / √2), in the sensor's unit.
    pub rms: f64,
    /// Its phase against the shaft angle from the window's start, rad (cos convention).
    pub phase: f64,
}

/// Accumulates one sensor's windows. The phasors e^{−j o φ} of its orders come from the
/// bank, which computes them once per sample for all sensors.
#[derive(Debug, Clone)]
pub struct Tracker {
    /// Indices into the bank's table of phasors, and the shaft orders.
    pub(crate) order_index: Vec<usize>,
    pub(crate) orders: Vec<f64>,
    pub(crate) pinion_teeth: u32,
    /// 1 / the window length in mesh phase, 1/rad.
    inv_window: f64,
    current: i64,
    entered_low: bool,
    entered_high: bool,
    weight: f64,
    n: u64,
    first: u64,
    sum_sq: f64,
    sum_sq_a: f64,
    clipped: u64,
    re: [f64; MAX_ORDERS],
    im: [f64; MAX_ORDERS],
    last: Window,
}

/// A run of samples for [`Tracker::push_run`] (its doc says what each field is).
pub struct Run<'a, R: Fn(usize) -> (f64, f64, bool)> {
    pub(crate) index0: u64,
    pub(crate) reading: R,
    pub(crate) track: &'a [(bool, f64, f64)],
    pub(crate) phasors: &'a [(f64, f64)],
    pub(crate) stride: usize,
}

/// What a finished window gives.
#[derive(Debug, Clone, Copy, Default)]
pub struct Window {
    pub(crate) rms: f64,
    pub(crate) a_rms: f64,
    pub(crate) orders: [OrderLevel; MAX_ORDERS],
    pub(crate) first_sample: u64,
    pub(crate) samples: u64,
    pub(crate) clipped: u64,
}

impl Tracker {
    /// A tracker of `orders` (pinion shaft orders; `order_index` their places in the
    /// bank's phasor table) over windows of `revolutions` pinion revolutions.
    pub(crate) fn new(orders: Vec<f64>, order_index: Vec<usize>, pinion_teeth: u32, revolutions: u32) -> Tracker {
        Tracker {
            order_index,
            orders,
            pinion_teeth,
            inv_window: 1.0 / (std::f64::consts::TAU * pinion_teeth as f64 * revolutions as f64),
            current: 0,
            entered_low: true,
            entered_high: false,
            weight: 0.0,
            n: 0,
            first: 0,
            sum_sq: 0.0,
            sum_sq_a: 0.0,
            clipped: 0,
            re: [0.0; MAX_ORDERS],
            im: [0.0; MAX_ORDERS],
            last: Window::default(),
        }
    }
    /// Starts over as new at sample index 0: the partial window's sums are dropped (the
    /// latest finished window stays in `last`).
    pub(crate) fn reset(&mut self) {
        self.current = 0;
        self.entered_low = true;
        self.entered_high = false;
        self.clear(0);
    }
    fn clear(&mut self, first: u64) {
        self.weight = 0.0;
        self.n = 0;
        self.first = first;
        self.sum_sq = 0.0;
        self.sum_sq_a = 0.0;
        self.clipped = 0;
        self.re = [0.0; MAX_ORDERS];
        self.im = [0.0; MAX_ORDERS];
    }
    /// Add a run of samples: sample k has index `index0 + k`, its reading `reading(k)`
    /// (value, A-weighted value, clipped), `track[k]` = (tracked, rel, span): whether
    /// it is tracked, its phase from the reference (rad of mesh phase) and the phase it
    /// spans to the next sample; its phasors times that span, (cos o φ, −sin o φ)·span
    /// of the bank's orders (the bank weights them once for every sensor), are at
    /// `phasors[k * stride..]`. Untracked samples are skipped. Returns
    /// how many windows finished ([`Tracker::last`] holds the latest).
    ///
    /// Always inlined, with the window change out of line (`Tracker::enter`): it runs
    /// inside the bank's AVX2-compiled loop, where a call of its own per sample,
    /// returning the whole window by value, cost more than the accumulation (perf of
    /// `cargo bench --bench solver -- sensor`). Between window changes the sums are
    /// locals, monomorphised over the sensor's number of orders so that they stay in
    /// registers: with the per-sample form (one call per sample, and `enter` inside
    /// the loop) the compiler kept them in the struct, a store and a load per sample
    /// and sum (`step_block_tick` probe, fastest of 19 seconds of signal, 3 runs each:
    /// 12.7-13.7 against 13.5-14.5 ms). The sums are taken sample by sample in order,
    /// so runs of any length give the same values bit for bit.
    #[inline(always)]
    pub fn push_run<R: Fn(usize) -> (f64, f64, bool)>(&mut self, run: Run<'_, R>) -> u32 {
        match self.order_index.len() {
            0 => self.run::<0, R>(run),
            1 => self.run::<1, R>(run),
            2 => self.run::<2, R>(run),
            3 => self.run::<3, R>(run),
            4 => self.run::<4, R>(run),
            5 => self.run::<5, R>(run),
            6 => self.run::<6, R>(run),
            7 => self.run::<7, R>(run),
            _ => self.run::<MAX_ORDERS, R>(run),
        }
    }
    #[inline(always)]
    fn run<const K: usize, R: Fn(usize) -> (f64, f64, bool)>(&mut self, run: Run<'_, R>) -> u32 {
        let Run { index0, reading, track, phasors, stride } = run;
        let idx: [usize; K] = std::array::from_fn(|j| self.order_index[j]);
        let (len, mut k, mut finished) = (track.len(), 0, 0);
        while k < len {
            let (mut n, mut first, mut ss, mut ssa) = (self.n, self.first, self.sum_sq, self.sum_sq_a);
            let (mut clipped, mut weight) = (self.clipped, self.weight);
            let mut re: [f64; K] = std::array::from_fn(|j| self.re[j]);
            let mut im: [f64; K] = std::array::from_fn(|j| self.im[j]);
            let mut change = None;
            while k < len {
                let (tracked, rel, span) = track[k];
                if tracked {
                    let w = self.window_of(rel);
                    if w != self.current {
                        change = Some(w);
                        break;
                    }
                    let (v, va, c) = reading(k);
                    if n == 0 {
                        first = index0.wrapping_add(k as u64);
                    }
                    n += 1;
                    ss += v * v;
                    ssa += va * va;
                    clipped += u64::from(c);
                    weight += span;
                    let ph = &phasors[k * stride..];
                    for j in 0..K {
                        let (c, s) = ph[idx[j]];
                        re[j] += v * c;
                        im[j] += v * s;
                    }
                }
                k += 1;
            }
            (self.n, self.first, self.sum_sq, self.sum_sq_a) = (n, first, ss, ssa);
            (self.clipped, self.weight) = (clipped, weight);
            self.re[..K].copy_from_slice(&re);
            self.im[..K].copy_from_slice(&im);
            // The sample that changed window is summed into the new one on the next
            // pass (`current` is then its window).
            if let Some(w) = change {
                if self.enter(w, index0.wrapping_add(k as u64)) {
                    finished += 1;
                }
            }
        }
        finished
    }
    /// The window of phase `rel`. A little slack so that a sample computed a rounding
    /// error short of a boundary still starts the next window (it also covers the
    /// rounding of the product by the inverse, where a division per sample and sensor
    /// was a tenth of the tracking); floor() by truncation (baseline x86-64 calls libm for
    /// `floor`).
    #[inline(always)]
    fn window_of(&self, rel: f64) -> i64 {
        let x = rel * self.inv_window + 1e-9;
        let t = x as i64;
        if (t as f64) > x {
            t - 1
        } else {
            t
        }
    }
    /// The phase entered window `w`: finish the current one into `last` if the phase
    /// crossed it whole (then true), and start again.
    #[cold]
    #[inline(never)]
    fn enter(&mut self, w: i64, index: u64) -> bool {
        let whole = (w == self.current + 1 && self.entered_low) || (w == self.current - 1 && self.entered_high);
        let done = whole && self.n > 0 && self.weight > 0.0;
        if done {
            self.last = self.finish();
        }
        self.entered_low = w == self.current + 1;
        self.entered_high = w == self.current - 1;
        self.current = w;
        self.clear(index);
        done
    }
    /// The window [`Tracker::push_run`] finished last.
    pub fn last(&self) -> &Window {
        &self.last
    }
    fn finish(&self) -> Window {
        let mut orders = [OrderLevel::default(); MAX_ORDERS];
        // The window's own phase span (Θ within a sample's advance) normalises.
        let norm = 2.0 / self.weight;
        for (k, o) in self.orders.iter().enumerate() {
            let (re, im) = (self.re[k] * norm, self.im[k] * norm);
            orders[k] = OrderLevel {
                shaft_order: *o,
                mesh_order: o / self.pinion_teeth as f64,
                rms: re.hypot(im) / std::f64::consts::SQRT_2,
                phase: im.atan2(re),
            };
        }
        let n = self.n as f64;
        Window {
            rms: (self.sum_sq / n).sqrt(),
            a_rms: (self.sum_sq_a / n).sqrt(),
            orders,
            first_sample: self.first,
            samples: self.n,
            clipped: self.clipped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_messages() {
        let spec = |mesh: &[f64], shaft: &[f64], r: u32| OrderSpec {
            mesh_orders: mesh.to_vec(),
            shaft_orders: shaft.to_vec(),
            window_revolutions: r,
        };
        let err = |s: OrderSpec| s.validate(9).unwrap_err().to_string();
        assert_eq!(err(spec(&[1.0; 5], &[1.0; 4], 1)), "9 orders: at most 8");
        assert_eq!(err(spec(&[1.0], &[], 0)), "window_revolutions 0 must be in 1..=1000");
        assert_eq!(
            err(spec(&[1.0], &[0.25], 2)),
            "shaft order 0.25 must be > 0 and a whole number of cycles in the window of 2 pinion revolution(s) (a \
             multiple of 1/2)"
        );
        assert_eq!(spec(&[1.0], &[0.5], 2).validate(9), Ok(()));
    }
}
