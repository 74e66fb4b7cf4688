//! Loop statistics the control thread records without allocating or locking: log-linear
//! histograms of nanosecond durations (0.4 % resolution, exact below 256 ns) in atomics that
//! another thread may read at any time.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

const SUB_BITS: u32 = 7;
const SUB: u64 = 1 << SUB_BITS; // 128 sub-buckets per power of two above LINEAR
const LINEAR: u64 = 2 * SUB; // exact below 256
const N_BUCKETS: usize = (LINEAR + (64 - (SUB_BITS + 1)) as u64 * SUB) as usize;

fn bucket(v: u64) -> usize {
    if v < LINEAR {
        return v as usize;
    }
    let e = 63 - v.leading_zeros(); // ≥ 8
    let shift = e - SUB_BITS;
    let m = v >> shift; // in [128, 256)
    (LINEAR + (e - (SUB_BITS + 1)) as u64 * SUB + (m - SUB)) as usize
}

/// Range [lower, upper] of the values in bucket `i`.
fn bucket_range(i: usize) -> (u64, u64) {
    let i = i as u64;
    if i < LINEAR {
        return (i, i);
    }
    let e = (i - LINEAR) / SUB + (SUB_BITS + 1) as u64;
    let m = (i - LINEAR) % SUB + SUB;
    let shift = e - SUB_BITS as u64;
    (m << shift, ((m + 1) << shift).wrapping_sub(1))
}

/// A histogram of u64 values (nanoseconds).
pub struct Histogram {
    buckets: Box<[AtomicU64]>,
    count: AtomicU64,
    sum: AtomicU64,
    max: AtomicU64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

/// Percentiles of a histogram, in microseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// Number of samples.
    pub count: u64,
    /// Mean (µs).
    pub mean: f64,
    /// Median (µs).
    pub p50: f64,
    /// 99th percentile (µs).
    pub p99: f64,
    /// 99.9th percentile (µs).
    pub p999: f64,
    /// Largest (µs, exact).
    pub max: f64,
}

impl Histogram {
    /// An empty histogram (allocates its buckets once).
    pub fn new() -> Self {
        Histogram {
            buckets: (0..N_BUCKETS).map(|_| AtomicU64::new(0)).collect(),
            count: AtomicU64::new(0),
            sum: AtomicU64::new(0),
            max: AtomicU64::new(0),
        }
    }

    /// Adds a sample. Lock-free, allocation-free.
    pub fn record(&self, v: u64) {
        self.buckets[bucket(v)].fetch_add(1, Ordering::Relaxed);
        self.count.fetch_add(1, Ordering::Relaxed);
        self.sum.fetch_add(v, Ordering::Relaxed);
        self.max.fetch_max(v, Ordering::Relaxed);
    }

    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::Relaxed)
    }

    /// The value below which a fraction `q` of the samples lie (bucket midpoint, at most the
    /// exact maximum); 0 when empty.
    pub fn quantile(&self, q: f64) -> u64 {
        let count = self.count();
        if count == 0 {
            return 0;
        }
        let rank = ((q * count as f64).ceil() as u64).clamp(1, count);
        let mut seen = 0;
        for (i, b) in self.buckets.iter().enumerate() {
            seen += b.load(Ordering::Relaxed);
            if seen >= rank {
                let (lo, hi) = bucket_range(i);
                return (lo + (hi - lo) / 2).min(self.max.load(Ordering::Relaxed));
            }
        }
        self.max.load(Ordering::Relaxed)
    }

    /// Summary in microseconds.
    pub fn percentiles(&self) -> Percentiles {
        let count = self.count();
        let us = |ns: u64| ns as f64 * 1e-3;
        Percentiles {
            count,
            mean: if count > 0 {
                self.sum.load(Ordering::Relaxed) as f64 / count as f64 * 1e-3
            } else {
                0.0
            },
            p50: us(self.quantile(0.5)),
            p99: us(self.quantile(0.99)),
            p999: us(self.quantile(0.999)),
            max: us(self.max.load(Ordering::Relaxed)),
        }
    }
}

/// What the control loop records, shared with the thread that reports progress.
#[derive(Default)]
pub struct LoopStats {
    /// Wake-to-wake time of consecutive ticks (ns).
    pub period: Histogram,
    /// |period − nominal period| (ns).
    pub period_error: Histogram,
    /// Wake time − deadline (ns).
    pub wake_latency: Histogram,
    /// Work of one tick, wake to done (ns).
    pub exec: Histogram,
    /// Work of [`crate::control::ControlLoop::prepare`] after each tick, with `precompute` (ns).
    pub prepare: Histogram,
    /// Ticks run.
    pub ticks: AtomicU64,
    /// Ticks that finished after the next tick's deadline.
    pub misses: AtomicU64,
    /// Deadlines skipped entirely after an overrun of more than a period.
    pub skipped: AtomicU64,
    /// Solver time of the last tick (f64 bits).
    pub time_s_bits: AtomicU64,
}

impl LoopStats {
    /// Solver time of the last tick (s).
    pub fn time_s(&self) -> f64 {
        f64::from_bits(self.time_s_bits.load(Ordering::Relaxed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_cover_every_value_in_order() {
        let mut last = 0;
        for v in (0..5000u64).chain([1 << 20, (1 << 20) + 12345, u64::MAX / 3, u64::MAX]) {
            let b = bucket(v);
            assert!(b < N_BUCKETS);
            let (lo, hi) = bucket_range(b);
            assert!(lo <= v && v <= hi, "{v}: bucket {b} = [{lo}, {hi}]");
            assert!(b >= last || v > 5000);
            last = b;
            assert!((hi - lo) as f64 <= v as f64 / 127.0 + 1.0, "{v}: resolution");
        }
    }

    #[test]
    fn quantiles() {
        let h = Histogram::new();
        assert_eq!(h.quantile(0.5), 0);
        for v in 1..=1000u64 {
            h.record(v * 1000); // 1 … 1000 µs
        }
        let p = h.percentiles();
        assert_eq!(p.count, 1000);
        assert!((p.p50 - 500.0).abs() < 3.0, "{p:?}");
        assert!((p.p99 - 990.0).abs() < 5.0, "{p:?}");
        assert!((p.p999 - 999.0).abs() < 5.0, "{p:?}");
        assert_eq!(p.max, 1000.0);
        assert!((p.mean - 500.5).abs() < 1e-9);
    }
}
