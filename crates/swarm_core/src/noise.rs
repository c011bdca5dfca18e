//! Counter-based noise: the value for (seed, agent, step, channel) is a pure function of
//! them, so noise needs no state, does not depend on thread count, and resumes exactly.

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A standard normal deviate for `(seed, agent, step, channel)`, by Box–Muller.
pub fn normal(seed: u64, agent: u32, step: u64, channel: u32) -> f64 {
    let key = splitmix64(
        seed ^ splitmix64(
            u64::from(agent) ^ splitmix64(step ^ splitmix64(u64::from(channel) + 0x004e_4f49_5345)),
        ),
    );
    let a = splitmix64(key);
    let b = splitmix64(a);
    // Uniforms in (0, 1] and [0, 1).
    let u1 = ((a >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64);
    let u2 = (b >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deviates_are_standard_normal_and_repeatable() {
        let n = 200_000;
        let xs: Vec<f64> = (0..n)
            .map(|k| normal(7, (k % 1000) as u32, (k / 1000) as u64, 0))
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
        assert!(xs.iter().all(|x| x.is_finite()));
        assert_eq!(normal(7, 3, 4, 1), normal(7, 3, 4, 1));
        assert_ne!(normal(7, 3, 4, 1), normal(7, 3, 4, 2));
        assert_ne!(normal(7, 3, 4, 1), normal(8, 3, 4, 1));
    }
}
