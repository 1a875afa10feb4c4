//! Counter-based random draws: every number is a pure function of `(seed, stream, counter)`,
//! so a draw does not depend on which thread makes it, or on the draws made before it.
//!
//! The generator is SplitMix64's finalizer (Steele, Lea and Flood, 2014) applied to the key
//! chained from the three words: a 64-bit mix with full avalanche, the same construction that
//! seeds the xoshiro generators. A robustness study gives sample `i` the stream `i` and draws
//! its parameters and its measurement noise at fixed counters of that stream, so sample `i`'s
//! plant and noise are the same on one thread or many, and the same for every method.

/// SplitMix64's output function: a bijective mix of a 64-bit word.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The 64-bit word at `counter` of stream `stream` of `seed`.
#[inline]
pub fn word(seed: u64, stream: u64, counter: u64) -> u64 {
    mix(mix(mix(seed) ^ stream) ^ counter)
}

/// A uniform draw in `[0, 1)` (53 bits) at `counter` of `stream`.
#[inline]
pub fn uniform(seed: u64, stream: u64, counter: u64) -> f64 {
    (word(seed, stream, counter) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal draw at `counter` of `stream` (Box-Muller from the uniforms at counters
/// `2 counter` and `2 counter + 1`).
#[inline]
pub fn normal(seed: u64, stream: u64, counter: u64) -> f64 {
    let c = counter.wrapping_mul(2);
    // 1 - u lies in (0, 1]: the logarithm is finite
    let u1 = 1.0 - uniform(seed, stream, c);
    let u2 = uniform(seed, stream, c.wrapping_add(1));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_have_the_moments_of_their_distributions_and_streams_differ() {
        let n = 200_000u64;
        let (mut m1, mut m2) = (0.0, 0.0);
        let (mut n1, mut n2, mut n4) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let u = uniform(7, 3, k);
            assert!((0.0..1.0).contains(&u));
            m1 += u;
            m2 += u * u;
            let z = normal(7, 3, k);
            n1 += z;
            n2 += z * z;
            n4 += z * z * z * z;
        }
        let nf = n as f64;
        // uniform: mean 1/2, variance 1/12; normal: mean 0, variance 1, kurtosis 3 (within
        // about five standard errors of each estimate)
        assert!((m1 / nf - 0.5).abs() < 5.0 * (1.0f64 / 12.0 / nf).sqrt());
        assert!((m2 / nf - m1 * m1 / nf / nf - 1.0 / 12.0).abs() < 1e-3);
        assert!((n1 / nf).abs() < 5.0 / nf.sqrt());
        assert!((n2 / nf - 1.0).abs() < 5.0 * (2.0 / nf).sqrt());
        assert!((n4 / nf - 3.0).abs() < 0.1);
        // another stream, another seed: other numbers; the same key: the same number
        assert_ne!(word(7, 3, 0), word(7, 4, 0));
        assert_ne!(word(7, 3, 0), word(8, 3, 0));
        assert_eq!(word(7, 3, 11), word(7, 3, 11));
    }
}
