//! A small deterministic generator (xorshift64), for what must come out the same every run:
//! property tests, mutated files, benchmarks' scattered strokes. Never for anything secret.

#[derive(Clone, Copy, Debug)]
pub struct Xorshift(u64);

impl Xorshift {
    /// The generator from `seed`; a zero seed (xorshift's one fixed point) is moved off it.
    pub fn new(seed: u64) -> Self {
        Self(if seed == 0 { 0x9e37_79b9_7f4a_7c15 } else { seed })
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// A number in `[lo, hi)`, in steps of a ten-thousandth of the range.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() % 10_000) as f64 / 10_000.0
    }
}

#[cfg(test)]
mod tests {
    use super::Xorshift;

    #[test]
    fn the_sequence_is_xorshift64_and_a_zero_seed_still_moves() {
        let mut x = Xorshift::new(1);
        // 1 → 1 ^ 1 << 13 = 8193 → 8193 ^ 8193 >> 7 = 8257 → 8257 ^ 8257 << 17.
        assert_eq!(x.next_u64(), 8257 | 8257 << 17);
        let mut zero = Xorshift::new(0);
        assert_ne!(zero.next_u64(), 0);
        let r = Xorshift::new(7).range(-2.0, 3.0);
        assert!((-2.0..3.0).contains(&r), "{r}");
    }
}
