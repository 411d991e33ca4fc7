//! The stitcher's random numbers: SplitMix64, seeded per placement, so a layout depends only on
//! its template, target and seed.

#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// Neighbouring seeds (1, 2, 3: what designers type) must give unrelated sequences, so the
    /// seed is run through the mixer once instead of being the counter's start: started from
    /// nearby counters, the first draws of seeds 0..9 all fell in the middle half of 0..1.
    pub fn new(seed: u64) -> Self {
        let mut r = Rng(seed ^ 0x853c_49e6_748f_ea9b);
        Rng(r.next_u64())
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in 0..1.
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// An index drawn with the given (positive) weights; `None` when there are none.
    pub fn weighted(&mut self, weights: &[f32]) -> Option<usize> {
        let total: f32 = weights.iter().sum();
        if weights.is_empty() || total <= 0.0 {
            return None;
        }
        let mut x = self.unit() * total;
        for (i, w) in weights.iter().enumerate() {
            if x < *w {
                return Some(i);
            }
            x -= w;
        }
        Some(weights.len() - 1)
    }
}
