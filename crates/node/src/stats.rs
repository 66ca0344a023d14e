//! Fixed-size statistics for the real-time loop (no allocation after construction).

/// Tick compute times over one reporting window.
#[derive(Debug, Clone)]
pub struct TickTimes {
    buf: Box<[f64]>,
    scratch: Box<[f64]>,
    len: usize,
    sum: f64,
    max: f64,
}

/// Summary of a window, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickSummary {
    /// Ticks in the window.
    pub count: usize,
    /// Mean compute time, µs.
    pub mean_us: f64,
    /// 99th-percentile compute time, µs.
    pub p99_us: f64,
    /// Longest compute time, µs.
    pub max_us: f64,
}

impl TickTimes {
    /// Room for `capacity` ticks (at least 1), allocated now.
    pub fn new(capacity: usize) -> Self {
        let c = capacity.max(1);
        TickTimes { buf: vec![0.0; c].into(), scratch: vec![0.0; c].into(), len: 0, sum: 0.0, max: 0.0 }
    }

    /// Record one tick's compute time, s. Beyond capacity, the sample replaces an older
    /// one (mean and max stay exact; p99 is then over the last `capacity` ticks).
    pub fn record(&mut self, seconds: f64) {
        let us = seconds * 1e6;
        let i = self.len % self.buf.len();
        self.buf[i] = us;
        self.len += 1;
        self.sum += us;
        self.max = self.max.max(us);
    }

    /// Summary of the window so far, then start a new window.
    pub fn take(&mut self) -> TickSummary {
        let n = self.len.min(self.buf.len());
        if self.len == 0 {
            return TickSummary::default();
        }
        self.scratch[..n].copy_from_slice(&self.buf[..n]);
        let s = &mut self.scratch[..n];
        s.sort_unstable_by(f64::total_cmp);
        let idx = ((n as f64 * 0.99).ceil() as usize).clamp(1, n) - 1;
        let out =
            TickSummary { count: self.len, mean_us: self.sum / self.len as f64, p99_us: s[idx], max_us: self.max };
        self.len = 0;
        self.sum = 0.0;
        self.max = 0.0;
        out
    }
}

/// At most one message per interval per kind, counting what it held back.
#[derive(Debug, Clone, Default)]
pub struct RateLimit {
    last: Option<std::time::Instant>,
    suppressed: u64,
}

impl RateLimit {
    /// Some(number suppressed since the last pass) when a message may go out now.
    pub fn pass(&mut self, every: std::time::Duration) -> Option<u64> {
        let now = std::time::Instant::now();
        match self.last {
            Some(t) if now.duration_since(t) < every => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last = Some(now);
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }

    /// Some(number suppressed) once the interval since the last message has passed
    /// with messages held back: so a burst's count is told when it ends, not only at
    /// the next message.
    pub fn close(&mut self, every: std::time::Duration) -> Option<u64> {
        match self.last {
            Some(t) if self.suppressed > 0 && t.elapsed() >= every => {
                self.last = None;
                Some(std::mem::take(&mut self.suppressed))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p99_mean_max() {
        let mut t = TickTimes::new(1000);
        for i in 1..=100 {
            t.record(i as f64 * 1e-6);
        }
        let s = t.take();
        assert_eq!(s.count, 100);
        assert!((s.mean_us - 50.5).abs() < 1e-9);
        assert!((s.p99_us - 99.0).abs() < 1e-9);
        assert!((s.max_us - 100.0).abs() < 1e-9);
        assert_eq!(t.take().count, 0);
    }

    #[test]
    fn rate_limit_counts_suppressed() {
        let mut r = RateLimit::default();
        assert_eq!(r.pass(std::time::Duration::from_secs(60)), Some(0));
        assert_eq!(r.pass(std::time::Duration::from_secs(60)), None);
        assert_eq!(r.pass(std::time::Duration::from_secs(60)), None);
        assert_eq!(r.pass(std::time::Duration::ZERO), Some(2));
        assert_eq!(r.close(std::time::Duration::ZERO), None, "nothing held back");
        assert_eq!(r.pass(std::time::Duration::from_secs(60)), None);
        assert_eq!(r.close(std::time::Duration::from_secs(60)), None, "window still open");
        assert_eq!(r.close(std::time::Duration::ZERO), Some(1));
        assert_eq!(r.pass(std::time::Duration::from_secs(60)), Some(0), "a new window");
    }
}
