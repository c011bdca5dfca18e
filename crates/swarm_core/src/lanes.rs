//! Elementary functions over many agents at once, reproducible on every CPU.
//!
//! `exp` and `sin_cos` are written once per precision as branch-free element functions
//! (`Real::exp`, `Real::sin_cos`): IEEE additions, multiplications, comparisons turned into
//! selects, and bit operations, nothing else. No fused multiply-add, no libm call, no table.
//! A loop over a pack of lanes calling them is vectorised by the compiler at whatever width
//! the enabled target features allow, and because every lane performs exactly the same
//! sequence of correctly rounded operations, the result is bit-identical whichever width
//! runs. [`SimdPath`] names the widths; the packed engine compiles its kernel once per path
//! (`#[target_feature]`) and picks one at run time from CPU feature detection, so the binary
//! runs on any x86-64.
//!
//! Accuracy (measured against the standard library by the tests of this module):
//!
//! | function | f64 | f32 |
//! |---|---|---|
//! | `exp(x)`, x in [-700, 700] | within 2 ulp | within 2 ulp |
//! | `sin`/`cos`, absolute error | 2.3e-16 | 1.2e-7 |
//!
//! `exp` saturates: arguments below -708 (f64) or -87 (f32) return a tiny normal number
//! instead of a subnormal or zero, and arguments above 709 (88) return `exp(709)` (`exp(88)`);
//! NaN stays NaN. `sin_cos` reduces by π/2 in three parts (Cody and Waite), which is exact for
//! |x| below [`Real::TRIG_LIMIT`]; larger or non-finite arguments are passed to the standard
//! library, lane by lane, in every path alike.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

use serde::{Deserialize, Serialize};

/// A floating-point type the packed engine can run in: `f64` (the seed-exact default) or
/// `f32`.
pub trait Real:
    Copy
    + Send
    + Sync
    + Default
    + PartialOrd
    + Debug
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The largest |x| whose `sin_cos` the vector reduction handles.
    const TRIG_LIMIT: Self;
    /// The precision's name as scenarios and the bench write it: `"f64"` or `"f32"`.
    const NAME: &'static str;
    /// The nearest value of this type (`as` conversion).
    fn from_f64(x: f64) -> Self;
    /// The exact value as an `f64`.
    fn to_f64(self) -> f64;
    /// `e^x` by the lane algorithm.
    fn exp(x: Self) -> Self;
    /// `(sin x, cos x)` by the lane algorithm, for |x| <= `TRIG_LIMIT`.
    fn sin_cos_reduced(x: Self) -> (Self, Self);
    /// `(sin x, cos x)` from the standard library, for the lanes outside `TRIG_LIMIT`.
    fn sin_cos_std(x: Self) -> (Self, Self);
    /// Absolute value.
    fn abs(self) -> Self;
    /// Euclidean remainder, as the standard library computes it.
    fn rem_euclid(self, rhs: Self) -> Self;
    /// Round half to even, by adding and subtracting 1.5 * 2^mantissa bits (exact for |x|
    /// below 2^(mantissa - 1)).
    fn round_even(self) -> Self;
    /// Whether the value is finite.
    fn is_finite(self) -> bool;

    /// `(sin x, cos x)` by the lane algorithm, or the standard library outside `TRIG_LIMIT`.
    #[inline(always)]
    fn sin_cos(x: Self) -> (Self, Self) {
        if x.abs() <= Self::TRIG_LIMIT {
            Self::sin_cos_reduced(x)
        } else {
            Self::sin_cos_std(x)
        }
    }
}

/// Writes the element algorithms for one precision; the constants differ, the steps do not.
macro_rules! real_impl {
    (
        $f:ty, $bits:ty, $name:literal,
        mantissa = $mant:literal, bias = $bias:literal,
        exp_range = ($lo:literal, $hi:literal),
        ln2 = ($ln2_hi:expr, $ln2_lo:expr),
        exp_poly = [$($e:expr),*],
        pio2 = ($p1:expr, $p2:expr, $p3:expr),
        trig_limit = $limit:expr,
        sin_poly = [$($s:expr),*],
        cos_poly = [$($c:expr),*]
    ) => {
        impl Real for $f {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TRIG_LIMIT: Self = $limit;
            const NAME: &'static str = $name;

            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                x as $f
            }

            #[inline(always)]
            fn to_f64(self) -> f64 {
                f64::from(self)
            }

            #[inline(always)]
            fn exp(x: Self) -> Self {
                // Saturate into the range where 2^k is a normal number.
                let x = if x < $lo { $lo } else if x > $hi { $hi } else { x };
                // x = k ln2 + r, |r| <= ln2 / 2, with k rounded to nearest by the magic
                // constant, which also leaves k in the low bits of t.
                const MAGIC: $f = 1.5 * (1u64 << $mant) as $f;
                let t = x * std::f64::consts::LOG2_E as $f + MAGIC;
                let k = t - MAGIC;
                let r = (x - k * $ln2_hi) - k * $ln2_lo;
                // Taylor series of e^r by Horner's rule, highest power first.
                let mut p: $f = 0.0;
                $( p = p * r + $e; )*
                let ki = t.to_bits().wrapping_sub(MAGIC.to_bits());
                let scale = <$f>::from_bits(ki.wrapping_add($bias) << $mant);
                p * scale
            }

            #[inline(always)]
            fn sin_cos_reduced(x: Self) -> (Self, Self) {
                const MAGIC: $f = 1.5 * (1u64 << $mant) as $f;
                let t = x * std::f64::consts::FRAC_2_PI as $f + MAGIC;
                let k = t - MAGIC;
                let r = ((x - k * $p1) - k * $p2) - k * $p3;
                let z = r * r;
                // sin r = r + r z (s1 + z (s2 + ...)), cos r = 1 - z/2 + z^2 (c2 + z (c3 + ...)).
                let mut ps: $f = 0.0;
                $( ps = ps * z + $s; )*
                let mut pc: $f = 0.0;
                $( pc = pc * z + $c; )*
                let sin_r = r + r * z * ps;
                let cos_r = (1.0 - 0.5 * z) + z * z * pc;
                // The quadrant k mod 4 picks and signs the pair.
                let q = t.to_bits().wrapping_sub(MAGIC.to_bits());
                let swap = q & 1 != 0;
                let (a, b) = if swap { (cos_r, sin_r) } else { (sin_r, cos_r) };
                const SIGN_SHIFT: u32 = <$bits>::BITS - 2;
                let sin_sign = (q & 2) << SIGN_SHIFT;
                let cos_sign = (q.wrapping_add(1) & 2) << SIGN_SHIFT;
                (
                    <$f>::from_bits(a.to_bits() ^ sin_sign),
                    <$f>::from_bits(b.to_bits() ^ cos_sign),
                )
            }

            #[inline]
            fn sin_cos_std(x: Self) -> (Self, Self) {
                x.sin_cos()
            }

            #[inline(always)]
            fn abs(self) -> Self {
                <$f>::from_bits(self.to_bits() & !(1 << (<$bits>::BITS - 1)))
            }

            #[inline]
            fn rem_euclid(self, rhs: Self) -> Self {
                <$f>::rem_euclid(self, rhs)
            }

            #[inline(always)]
            fn round_even(self) -> Self {
                const MAGIC: $f = 1.5 * (1u64 << $mant) as $f;
                (self + MAGIC) - MAGIC
            }

            #[inline(always)]
            fn is_finite(self) -> bool {
                <$f>::is_finite(self)
            }
        }
    };
}

real_impl!(
    f64,
    u64,
    "f64",
    mantissa = 52,
    bias = 1023,
    exp_range = (-708.0, 709.0),
    // fdlibm's split of ln 2: the high part has 11 trailing zero bits, so k * hi is exact.
    ln2 = (6.931_471_803_691_238e-1, 1.908_214_929_270_587_7e-10),
    // 1/13!, ..., 1/2!, 1, 1: the error of the truncated series is below 5e-18 on |r| <= ln2/2.
    exp_poly = [
        1.0 / 6_227_020_800.0,
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0
    ],
    // fdlibm's three 33-bit parts of pi/2: k * part is exact for |k| < 2^20.
    pio2 = (
        1.570_796_326_734_125_6,
        6.077_100_506_303_966e-11,
        2.022_266_248_711_166_5e-21
    ),
    trig_limit = 8.0e5,
    // -1/3!, 1/5!, ..., 1/17! (highest first): truncation below 5e-17 on |r| <= pi/4.
    sin_poly = [
        1.0 / 355_687_428_096_000.0,
        -1.0 / 1_307_674_368_000.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 39_916_800.0,
        1.0 / 362_880.0,
        -1.0 / 5_040.0,
        1.0 / 120.0,
        -1.0 / 6.0
    ],
    // -1/18!, 1/16!, ..., 1/4! (highest first).
    cos_poly = [
        -1.0 / 6_402_373_705_728_000.0,
        1.0 / 20_922_789_888_000.0,
        -1.0 / 87_178_291_200.0,
        1.0 / 479_001_600.0,
        -1.0 / 3_628_800.0,
        1.0 / 40_320.0,
        -1.0 / 720.0,
        1.0 / 24.0
    ]
);

real_impl!(
    f32,
    u32,
    "f32",
    mantissa = 23,
    bias = 127,
    exp_range = (-87.0, 88.0),
    // Cephes's split of ln 2 for single precision.
    ln2 = (0.693_359_4, -2.121_944_4e-4),
    // 1/7!, ..., 1/2!, 1, 1.
    exp_poly = [
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0
    ],
    // Cephes's parts of pi/4, doubled: the first two have few bits, so k * part is exact for
    // small k.
    pio2 = (1.570_312_5, 4.837_513e-4, 7.549_79e-8),
    trig_limit = 8192.0,
    // 1/9!, -1/7!, 1/5!, -1/3! (highest first).
    sin_poly = [1.0 / 362_880.0, -1.0 / 5_040.0, 1.0 / 120.0, -1.0 / 6.0],
    // -1/10!, 1/8!, -1/6!, 1/4! (highest first).
    cos_poly = [-1.0 / 3_628_800.0, 1.0 / 40_320.0, -1.0 / 720.0, 1.0 / 24.0]
);

/// `v[i] = exp(v[i])` for every lane.
#[inline(always)]
pub fn exp_lanes<F: Real, const N: usize>(v: &mut [F; N]) {
    for x in v.iter_mut() {
        *x = F::exp(*x);
    }
}

/// `(sin[i], cos[i]) = sin_cos(x[i])` for every lane: the vector reduction for all lanes,
/// then the standard library for the rare lanes beyond `F::TRIG_LIMIT`.
#[inline(always)]
pub fn sin_cos_lanes<F: Real, const N: usize>(x: &[F; N], sin: &mut [F; N], cos: &mut [F; N]) {
    let mut all_small = true;
    for i in 0..N {
        let (s, c) = F::sin_cos_reduced(x[i]);
        sin[i] = s;
        cos[i] = c;
        all_small &= x[i].abs() <= F::TRIG_LIMIT;
    }
    if !all_small {
        for i in 0..N {
            // Written so that NaN takes this branch too.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(x[i].abs() <= F::TRIG_LIMIT) {
                (sin[i], cos[i]) = F::sin_cos_std(x[i]);
            }
        }
    }
}

/// A vector width the packed kernel is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SimdPath {
    /// The baseline of the target: SSE2 on x86-64 (two f64 lanes), whatever the compiler
    /// targets elsewhere.
    Baseline,
    /// AVX2: four f64 or eight f32 lanes.
    Avx2,
    /// AVX-512F/DQ: eight f64 or sixteen f32 lanes.
    Avx512,
}

impl SimdPath {
    /// Every path, narrowest first.
    pub const ALL: [SimdPath; 3] = [SimdPath::Baseline, SimdPath::Avx2, SimdPath::Avx512];

    /// The name `run.json` records and `--simd` accepts.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Baseline => "baseline",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// The path called `name`.
    pub fn from_name(name: &str) -> Option<SimdPath> {
        SimdPath::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether this CPU can run the path.
    pub fn is_supported(self) -> bool {
        match self {
            SimdPath::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512dq")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The paths this CPU can run, narrowest first.
    pub fn supported() -> Vec<SimdPath> {
        SimdPath::ALL
            .into_iter()
            .filter(|p| p.is_supported())
            .collect()
    }

    /// The widest path this CPU can run.
    pub fn detect() -> SimdPath {
        *SimdPath::supported()
            .last()
            .expect("the baseline is always supported")
    }
}

/// Calls `$body` (an expression generic over nothing but using `$F`) compiled for `$path`.
///
/// Each arm is a separate function carrying its own `#[target_feature]`, so the
/// `#[inline(always)]` element functions inside `$body` are vectorised at that width.
macro_rules! dispatch {
    ($path:expr, || $body:expr) => {{
        match $path {
            #[cfg(target_arch = "x86_64")]
            $crate::lanes::SimdPath::Avx512 => {
                $crate::lanes::dispatch_on!(Avx512, "avx512f,avx512dq", $body)
            }
            #[cfg(target_arch = "x86_64")]
            $crate::lanes::SimdPath::Avx2 => $crate::lanes::dispatch_on!(Avx2, "avx2", $body),
            _ => $body,
        }
    }};
}

/// One arm of [`dispatch!`]: `$body` compiled with the target features `$features` (a
/// literal per function, hence a macro), which SIMD path `$path` needs.
macro_rules! dispatch_on {
    ($path:ident, $features:literal, $body:expr) => {{
        #[target_feature(enable = $features)]
        fn run<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        debug_assert!($crate::lanes::SimdPath::$path.is_supported());
        // SAFETY: a path is only selected when the CPU reports its features
        // (`SimdPath::detect`, `Simulation::set_simd_path` and `with_path` check).
        unsafe { run(|| $body) }
    }};
}
pub(crate) use dispatch;
pub(crate) use dispatch_on;

/// Runs `f` compiled for `path`, so that the `#[inline(always)]` lane functions it calls are
/// vectorised at that width (for benchmarks of single kernels; the engine dispatches itself).
///
/// # Panics
///
/// If this CPU cannot run `path`.
pub fn with_path<R>(path: SimdPath, f: impl FnOnce() -> R) -> R {
    assert!(
        path.is_supported(),
        "this CPU cannot run the {} path",
        path.name()
    );
    dispatch!(path, || f())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps64(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    fn ulps32(a: f32, b: f32) -> u64 {
        u64::from((a.to_bits() as i32 - b.to_bits() as i32).unsigned_abs())
    }

    /// A deterministic spread of test points.
    fn points(n: usize, lo: f64, hi: f64) -> impl Iterator<Item = f64> {
        (0..n).map(move |i| {
            let u =
                ((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * u
        })
    }

    #[test]
    fn exp_f64_is_within_two_ulp_of_std() {
        let mut worst = 0;
        for x in points(400_000, -700.0, 700.0).chain(points(100_000, -1.0, 1.0)) {
            worst = worst.max(ulps64(<f64 as Real>::exp(x), x.exp()));
        }
        eprintln!("worst {worst} ulp");
        assert!(worst <= 2, "worst {worst} ulp");
        assert_eq!(<f64 as Real>::exp(0.0), 1.0);
        assert!(<f64 as Real>::exp(f64::NAN).is_nan());
        assert!(<f64 as Real>::exp(-1e6) >= 0.0 && <f64 as Real>::exp(-1e6) < 1e-300);
    }

    #[test]
    fn exp_f32_is_within_two_ulp_of_std() {
        let mut worst = 0;
        for x in points(400_000, -80.0, 80.0).chain(points(100_000, -1.0, 1.0)) {
            let x = x as f32;
            worst = worst.max(ulps32(<f32 as Real>::exp(x), x.exp()));
        }
        eprintln!("worst {worst} ulp");
        assert!(worst <= 2, "worst {worst} ulp");
    }

    #[test]
    fn sin_cos_f64_matches_std_to_a_few_e_minus_16() {
        let mut worst: f64 = 0.0;
        for x in points(400_000, -1000.0, 1000.0).chain(points(100_000, -7.0, 7.0)) {
            let (s, c) = <f64 as Real>::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        eprintln!("worst {worst:e}");
        assert!(worst <= 3.0e-16, "worst {worst:e}");
        // Beyond the reduction's range the standard library answers.
        assert_eq!(<f64 as Real>::sin_cos(1e9), 1e9_f64.sin_cos());
        assert!(<f64 as Real>::sin_cos(f64::INFINITY).0.is_nan());
    }

    #[test]
    fn sin_cos_f32_matches_std_to_a_few_e_minus_7() {
        let mut worst: f32 = 0.0;
        for x in points(400_000, -1000.0, 1000.0) {
            let x = x as f32;
            let (s, c) = <f32 as Real>::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        eprintln!("worst {worst:e}");
        assert!(worst <= 2.4e-7, "worst {worst:e}");
    }

    /// Every path computes the same bits for the same inputs.
    fn lanes_on<F: Real>(path: SimdPath, xs: &[F]) -> Vec<F> {
        let mut out = Vec::new();
        for chunk in xs.chunks_exact(64) {
            let mut e: [F; 64] = chunk.try_into().unwrap();
            let (mut s, mut c) = ([F::ZERO; 64], [F::ZERO; 64]);
            dispatch!(path, || {
                sin_cos_lanes(&e, &mut s, &mut c);
                exp_lanes(&mut e);
            });
            out.extend(e.into_iter().chain(s).chain(c));
        }
        out
    }

    #[test]
    fn every_supported_path_gives_the_same_bits() {
        let xs64: Vec<f64> = points(64 * 500, -900.0, 900.0)
            .chain(
                [f64::NAN, f64::INFINITY, -0.0, 1e7]
                    .into_iter()
                    .cycle()
                    .take(64),
            )
            .collect();
        let xs32: Vec<f32> = xs64.iter().map(|&x| x as f32).collect();
        let base64 = lanes_on(SimdPath::Baseline, &xs64);
        let base32 = lanes_on(SimdPath::Baseline, &xs32);
        // Element by element, the scalar function gives the same bits as any lane loop.
        for (i, chunk) in xs64.chunks_exact(64).enumerate() {
            for (j, &x) in chunk.iter().enumerate() {
                assert_eq!(
                    <f64 as Real>::exp(x).to_bits(),
                    base64[i * 192 + j].to_bits()
                );
            }
        }
        let supported = SimdPath::supported();
        eprintln!("paths on this CPU: {supported:?}");
        for path in supported {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&lanes_on(path, &xs64)), bits(&base64), "{path:?} f64");
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&lanes_on(path, &xs32)), bits(&base32), "{path:?} f32");
        }
    }
}
