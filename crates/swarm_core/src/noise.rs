//! Counter-based noise: the deviates for (seed, agent, step, pair) are a pure function of
//! them, so noise needs no state, does not depend on thread count or on the order agents are
//! stored in, and resumes exactly.
//!
//! Each (seed, step) gets a key once per tick ([`step_key`]), and each pair of channels of each
//! agent draws one 64-bit word from it, the key's [`splitmix64`] with the agent and the pair,
//! whose two 24-bit fields Box–Muller turns into two independent standard normal deviates
//! ([`normal_pair`]). Everything is integer mixing and the lane functions of
//! [`crate::lanes`], so a loop over lanes vectorises and every SIMD path gives the same bits.
//!
//! The deviates are computed in f32 whatever the working precision, and widened: 24 bits are
//! far more than a noise sample needs, single-precision `ln`, `sqrt` and `sin_cos` cost a
//! quarter of double precision's on the vector units, and so both precisions draw exactly the
//! same noise. The 24-bit uniforms bound a deviate at 5.8σ: a draw beyond that has
//! probability 8e-9.

use crate::components::AgentId;
use crate::lanes::Real;

/// The first pair of channels of the motors: sensors use pairs 0 and 1 (sensor `k` takes
/// component `k % 2` of pair `k / 2`), the two wheels pair 2.
pub(crate) const MOTOR_PAIR: u64 = 2;

/// The pair whose first component is the heading's noise.
pub const HEADING_PAIR: u64 = 3;

/// SplitMix64's finaliser: a bijective mix of 64 bits.
#[inline(always)]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The key of step `step` under `seed`, shared by every agent of the tick.
#[inline]
pub fn step_key(seed: u64, step: u64) -> u64 {
    splitmix64(seed ^ splitmix64(step ^ 0x004e_4f49_5345))
}

/// The word that channel pair `pair` of agent `agent` draws in the step whose [`step_key`] is
/// `key`: [`splitmix64`] of the key with the agent in the high half and the pair in the low
/// half, distinct for every (agent, pair) as SplitMix64's counters are.
#[inline(always)]
fn word(key: u64, agent: u32, pair: u64) -> u64 {
    splitmix64(key ^ ((u64::from(agent) << 32) | pair))
}

/// The Box–Muller inputs of one 64-bit word: a uniform in (0, 1] from its high 24 bits,
/// `(h + 1) · 2^−24`, and an angle of `l / 2^24` turns from the next 24 bits, as its quarter
/// turn and the rest in [−π/4, π/4), taken from the integer `l` so that no float reduction is
/// needed.
#[inline(always)]
fn draw(bits: u64) -> (f32, f32, u32) {
    const SCALE: f32 = 1.0 / (1 << 24) as f32;
    const RADIANS_PER_UNIT: f32 = std::f32::consts::TAU / (1 << 24) as f32;
    let high = (bits >> 40) as u32;
    let low = (bits >> 16) as u32 & 0x00ff_ffff;
    // The nearest quarter turn (2^22 units) and the signed rest, |rest| <= 2^21.
    let quadrant = (low + (1 << 21)) >> 22;
    let rest = low as i32 - (quadrant << 22) as i32;
    (
        (high + 1) as f32 * SCALE,
        rest as f32 * RADIANS_PER_UNIT,
        quadrant & 3,
    )
}

/// Box–Muller: two independent standard normal deviates from a uniform `u1` in (0, 1] and an
/// angle `rest + quadrant · π/2`.
#[inline(always)]
fn box_muller(u1: f32, rest: f32, quadrant: u32) -> (f32, f32) {
    let radius = (-2.0 * <f32 as Real>::ln(u1)).sqrt();
    let (sin, cos) = <f32 as Real>::sin_cos_quadrant(rest, quadrant);
    (radius * cos, radius * sin)
}

/// Two independent standard normal deviates for channel pair `pair` of agent `agent` in the
/// step whose [`step_key`] is `key`, computed in f32 and given in `F`.
#[inline(always)]
pub fn normal_pair<F: Real>(key: u64, agent: u32, pair: u64) -> (F, F) {
    let (u1, rest, quadrant) = draw(word(key, agent, pair));
    let (a, b) = box_muller(u1, rest, quadrant);
    (widen(a), widen(b))
}

/// Two independent uniform deviates in [−1, 1) for channel pair `pair` of agent `agent` in
/// the step whose [`step_key`] is `key`: the word's two 24-bit fields, `(field − 2^23) / 2^23`,
/// exact in f32 and so the same in both precisions.
#[inline(always)]
pub fn uniform_pair<F: Real>(key: u64, agent: u32, pair: u64) -> (F, F) {
    let (a, b) = uniform(word(key, agent, pair));
    (widen(a), widen(b))
}

#[inline(always)]
fn uniform(bits: u64) -> (f32, f32) {
    const SCALE: f32 = 1.0 / (1 << 23) as f32;
    let high = (bits >> 40) as i32;
    let low = (bits >> 16) as i32 & 0x00ff_ffff;
    (
        (high - (1 << 23)) as f32 * SCALE,
        (low - (1 << 23)) as f32 * SCALE,
    )
}

/// [`normal_pairs`], or uniform deviates in [−1, 1) ([`uniform_pair`]) when `uniform`.
#[inline(always)]
pub(crate) fn deviate_pairs<const L: usize>(
    key: u64,
    agents: &[AgentId; L],
    pair: u64,
    uniform_draws: bool,
    first: &mut [f32; L],
    second: &mut [f32; L],
) {
    if uniform_draws {
        for i in 0..L {
            (first[i], second[i]) = uniform(word(key, agents[i].0, pair));
        }
    } else {
        normal_pairs(key, agents, pair, first, second);
    }
}

/// A deviate in the working precision.
#[inline(always)]
pub(crate) fn widen<F: Real>(v: f32) -> F {
    F::from_f64(f64::from(v))
}

/// [`normal_pair`] for `L` agents at once, into `first` and `second` (in f32; [`widen`] gives
/// them in `F` with the bits of [`normal_pair`]): the integer mixing and the f32 arithmetic
/// each in a loop of its own, so that each vectorises at its own width (eight 64-bit lanes,
/// then sixteen f32 lanes on AVX-512) instead of both at the widest type's.
#[inline(always)]
pub(crate) fn normal_pairs<const L: usize>(
    key: u64,
    agents: &[AgentId; L],
    pair: u64,
    first: &mut [f32; L],
    second: &mut [f32; L],
) {
    let (mut u1, mut rest, mut quadrant) = ([0f32; L], [0f32; L], [0u32; L]);
    for i in 0..L {
        (u1[i], rest[i], quadrant[i]) = draw(word(key, agents[i].0, pair));
    }
    for i in 0..L {
        (first[i], second[i]) = box_muller(u1[i], rest[i], quadrant[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moments<F: Real>() -> (f64, f64, f64, f64) {
        let n = 200_000;
        let mut xs = Vec::with_capacity(n);
        for k in 0..n / 2 {
            let key = step_key(7, (k / 1000) as u64);
            let (a, b) = normal_pair::<F>(key, (k % 1000) as u32, (k % 3) as u64);
            xs.push(a.to_f64());
            xs.push(b.to_f64());
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let kurt = xs.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64 / (var * var);
        // The two deviates of a pair are uncorrelated.
        let cov = xs.chunks(2).map(|p| p[0] * p[1]).sum::<f64>() / (n / 2) as f64;
        (mean, var, kurt, cov)
    }

    #[test]
    fn uniform_deviates_cover_minus_one_to_one_evenly() {
        let n = 200_000;
        let mut xs = Vec::with_capacity(n);
        for k in 0..n / 2 {
            let key = step_key(3, (k / 1000) as u64);
            let (a, b) = uniform_pair::<f64>(key, (k % 1000) as u32, (k % 4) as u64);
            assert_eq!((a, b), {
                let (a32, b32) = uniform_pair::<f32>(key, (k % 1000) as u32, (k % 4) as u64);
                (f64::from(a32), f64::from(b32))
            });
            xs.push(a);
            xs.push(b);
        }
        assert!(xs.iter().all(|x| (-1.0..1.0).contains(x)));
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0 / 3.0).abs() < 0.01, "variance {var}");
        let below_half = xs.iter().filter(|x| x.abs() < 0.5).count() as f64 / n as f64;
        assert!((below_half - 0.5).abs() < 0.01, "{below_half}");
    }

    #[test]
    fn deviates_are_standard_normal_in_both_precisions() {
        for (mean, var, kurt, cov) in [moments::<f64>(), moments::<f32>()] {
            assert!(mean.abs() < 0.01, "mean {mean}");
            assert!((var - 1.0).abs() < 0.02, "variance {var}");
            assert!((kurt - 3.0).abs() < 0.1, "kurtosis {kurt}");
            assert!(cov.abs() < 0.01, "covariance {cov}");
        }
    }

    #[test]
    fn deviates_are_keyed_by_every_input() {
        let key = step_key(7, 4);
        let d = |key, agent, pair| normal_pair::<f64>(key, agent, pair);
        assert_eq!(d(key, 3, 1), d(key, 3, 1));
        assert_ne!(d(key, 3, 1), d(key, 3, 2));
        assert_ne!(d(key, 3, 1), d(key, 4, 1));
        assert_ne!(d(key, 3, 1), d(step_key(8, 4), 3, 1));
        assert_ne!(d(key, 3, 1), d(step_key(7, 5), 3, 1));
        // Both precisions draw the same deviates.
        let (a, b) = d(key, 3, 1);
        let (a32, b32) = normal_pair::<f32>(key, 3, 1);
        assert_eq!((a, b), (f64::from(a32), f64::from(b32)));
    }

    #[test]
    fn the_lane_form_gives_the_bits_of_the_element_form() {
        let key = step_key(3, 9);
        let agents: [AgentId; 64] = std::array::from_fn(|i| AgentId(7 * i as u32));
        for pair in 0..3 {
            let (mut a, mut b) = ([0.0; 64], [0.0; 64]);
            normal_pairs(key, &agents, pair, &mut a, &mut b);
            for i in 0..64 {
                let lanes = (widen::<f64>(a[i]), widen::<f64>(b[i]));
                assert_eq!(lanes, normal_pair::<f64>(key, agents[i].0, pair));
            }
        }
    }

    #[test]
    fn draws_cover_their_intervals_and_angles_exactly() {
        assert_eq!(draw(u64::MAX).0, 1.0);
        assert_eq!(draw(0), (2f32.powi(-24), 0.0, 0));
        // The angle's field, l / 2^24 turns, as a quarter turn and a rest.
        for turns in [
            0.0,
            0.1,
            0.25,
            0.3,
            0.5,
            0.6,
            0.75,
            0.9,
            1.0 - 2f64.powi(-24),
        ] {
            let low = (turns * (1u64 << 24) as f64) as u64;
            let (_, rest, quadrant) = draw(low << 16);
            let angle = f64::from(rest) + f64::from(quadrant) * std::f64::consts::FRAC_PI_2;
            let want = std::f64::consts::TAU * turns;
            let diff = (angle - want).rem_euclid(std::f64::consts::TAU);
            assert!(
                diff.min(std::f64::consts::TAU - diff) < 1e-6,
                "{turns}: {angle} vs {want}"
            );
            assert!(rest.abs() <= std::f32::consts::FRAC_PI_4, "{rest}");
        }
    }
}
