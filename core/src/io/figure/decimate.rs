//! Min-max decimation of a streamed run for its figure: the time axis in equal bins, and
//! of each bin the first and last sample and the samples where each value is smallest
//! and largest, in time order. A curve of a million steps keeps a few thousand points,
//! and every peak of the run is one of them (the summary's peaks appear in the figure).

/// The decimation of samples of `K` values each, fed in time order.
#[derive(Debug, Clone)]
pub struct MinMax<const K: usize> {
    width: f64,
    bin: Option<Bin<K>>,
    kept: Vec<(f64, [f64; K])>,
}

/// The bin being filled: its index, and its first, last, and each value's smallest and
/// largest samples.
#[derive(Debug, Clone, Copy)]
struct Bin<const K: usize> {
    index: i64,
    first: (f64, [f64; K]),
    last: (f64, [f64; K]),
    low: [(f64, [f64; K]); K],
    high: [(f64, [f64; K]); K],
}

impl<const K: usize> MinMax<K> {
    /// Bins of `width` \[s\] (positive) from t = 0.
    pub fn new(width: f64) -> Self {
        assert!(width > 0.0, "a bin has a positive width");
        MinMax { width, bin: None, kept: Vec::new() }
    }

    /// Takes the sample `values` at `t` (not before the previous one); a non-finite
    /// value is never a bin's extreme.
    pub fn add(&mut self, t: f64, values: [f64; K]) {
        let index = (t / self.width).floor() as i64;
        let sample = (t, values);
        match &mut self.bin {
            Some(bin) if bin.index == index => {
                bin.last = sample;
                for (k, &v) in values.iter().enumerate() {
                    if v < bin.low[k].1[k] || !bin.low[k].1[k].is_finite() {
                        bin.low[k] = sample;
                    }
                    if v > bin.high[k].1[k] || !bin.high[k].1[k].is_finite() {
                        bin.high[k] = sample;
                    }
                }
            }
            _ => {
                self.flush();
                self.bin = Some(Bin { index, first: sample, last: sample, low: [sample; K], high: [sample; K] });
            }
        }
    }

    /// Moves the bin being filled to the kept samples.
    fn flush(&mut self) {
        let Some(bin) = self.bin.take() else { return };
        let mut chosen: Vec<(f64, [f64; K])> = Vec::with_capacity(2 + 2 * K);
        chosen.push(bin.first);
        chosen.extend(bin.low);
        chosen.extend(bin.high);
        chosen.push(bin.last);
        chosen.sort_by(|a, b| a.0.total_cmp(&b.0));
        // One of each time: samples at one instant are one sample here.
        chosen.dedup_by(|a, b| a.0 == b.0 && a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()));
        self.kept.extend(chosen);
    }

    /// The kept samples, in time order.
    pub fn finish(mut self) -> Vec<(f64, [f64; K])> {
        self.flush();
        self.kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spike_between_kept_points_survives_and_the_count_is_bounded() {
        let mut d = MinMax::<1>::new(0.01);
        let (mut peak, mut trough) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..100_000 {
            let t = i as f64 * 1e-5;
            // A slow sine with one spike of one sample at 0.99 s and a dip at 0.3 s.
            let v = (t * 3.0).sin()
                + match i {
                    99_000 => 40.0,
                    30_000 => -7.0,
                    _ => 0.0,
                };
            (peak, trough) = (peak.max(v), trough.min(v));
            d.add(t, [v]);
        }
        let kept = d.finish();
        assert!(kept.len() <= 4 * 100, "{} points for 100 bins", kept.len());
        let max = kept.iter().map(|p| p.1[0]).fold(f64::NEG_INFINITY, f64::max);
        let min = kept.iter().map(|p| p.1[0]).fold(f64::INFINITY, f64::min);
        assert_eq!((max, min), (peak, trough), "the spike and the dip are kept");
        assert!(kept.windows(2).all(|w| w[0].0 < w[1].0), "in time order, one sample per time");
        assert_eq!(kept[0].0, 0.0);
        assert_eq!(kept.last().unwrap().0, 99_999.0 * 1e-5, "the last sample is kept");
    }

    #[test]
    fn each_value_of_a_pair_keeps_its_extremes() {
        let mut d = MinMax::<2>::new(1.0);
        for (t, a, b) in [(0.0, 1.0, 5.0), (0.2, 9.0, 0.0), (0.4, -3.0, 2.0), (0.6, 0.0, 8.0), (0.8, 1.0, 1.0)] {
            d.add(t, [a, b]);
        }
        let times: Vec<f64> = d.finish().iter().map(|p| p.0).collect();
        // first 0.0, a's max 0.2 and min 0.4, b's min 0.2 and max 0.6, last 0.8.
        assert_eq!(times, [0.0, 0.2, 0.4, 0.6, 0.8]);
    }
}
