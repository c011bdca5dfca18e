//! Elementary functions over many agents at once, reproducible on every CPU.
//!
//! `exp`, `sin_cos` and `ln` are written once per precision as branch-free element functions
//! (`Real::exp`, `Real::sin_cos`, `Real::ln`): IEEE additions, multiplications, divisions,
//! square roots, comparisons turned into selects, and bit operations, nothing else. No fused
//! multiply-add, no libm call, no table. A loop over a chunk of lanes calling them is
//! vectorised by the compiler at whatever width the enabled target features allow, and
//! because every lane performs exactly the same sequence of correctly rounded operations, the
//! result is bit-identical whichever width runs. [`SimdPath`] names the widths; the engine
//! compiles its kernels once per path (`#[target_feature]`) and picks one at run time from
//! CPU feature detection, so the binary runs on any x86-64.
//!
//! Accuracy (measured against the standard library by the tests of this module):
//!
//! | function | f64 | f32 |
//! |---|---|---|
//! | `exp(x)`, x in [-700, 700] | within 2 ulp | within 2 ulp |
//! | `sin`/`cos`, absolute error | 2.3e-16 | 1.2e-7 |
//! | `ln(x)`, x in (0, 1] | within 2 ulp | within 2 ulp |
//!
//! `exp` saturates: arguments below -708 (f64) or -87 (f32) return a tiny normal number
//! instead of a subnormal or zero, and arguments above 709 (88) return `exp(709)` (`exp(88)`);
//! NaN stays NaN. `sin_cos` reduces by π/2 in three parts (Cody and Waite), which is exact for
//! |x| below [`Real::TRIG_LIMIT`]; larger or non-finite arguments are passed to the standard
//! library, lane by lane, in every path alike. `ln` is meant for the noise generator's
//! uniforms, positive normal numbers.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// Vehicles per chunk: the lane count of the kernels' loops.
pub(crate) const LANES: usize = 64;

/// The SIMD path the kernels run on, detected from the CPU when the simulation is built.
#[derive(bevy_ecs::resource::Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimdChoice(pub SimdPath);

/// A floating-point type the engine can run in: `f64` (the seed-exact default) or `f32`.
///
/// Components that hold state ([`crate::Position`], [`crate::Heading`], …) are generic over
/// it; a system of your own that reads them is written generic too and added for the
/// simulation's precision with [`crate::with_precision!`].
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
    /// `(sin, cos)` of `r + quadrant · π/2` for `r` in [−π/4, π/4]: the polynomials and the
    /// quadrant's swap and signs, after a reduction done elsewhere.
    fn sin_cos_quadrant(r: Self, quadrant: u32) -> (Self, Self);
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
    /// Whether the two have the same bits (unlike `==`, tells -0 from +0 and equates a NaN
    /// with itself).
    fn same_bits(self, other: Self) -> bool;
    /// The correctly rounded square root (IEEE, so every vector width gives the same bits).
    fn sqrt(self) -> Self;
    /// `ln x` by the lane algorithm, for positive normal finite `x` (the uniforms of the
    /// noise generator, and the distances of the `Power` field); other inputs give
    /// unspecified values.
    fn ln(x: Self) -> Self;
    /// The values as `f32`, where this is `f32` (for kernels written for it).
    fn as_f32s(v: &[Self]) -> Option<&[f32]>;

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
        cos_poly = [$($c:expr),*],
        ln_poly = [$($l:expr),*],
        as_f32s = ($v:ident => $as_f32s:expr)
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
                let q = t.to_bits().wrapping_sub(MAGIC.to_bits());
                Self::sin_cos_quadrant(r, q as u32)
            }

            #[inline(always)]
            fn sin_cos_quadrant(r: Self, quadrant: u32) -> (Self, Self) {
                let z = r * r;
                // sin r = r + r z (s1 + z (s2 + ...)), cos r = 1 - z/2 + z^2 (c2 + z (c3 + ...)).
                let mut ps: $f = 0.0;
                $( ps = ps * z + $s; )*
                let mut pc: $f = 0.0;
                $( pc = pc * z + $c; )*
                let sin_r = r + r * z * ps;
                let cos_r = (1.0 - 0.5 * z) + z * z * pc;
                // The quadrant mod 4 picks and signs the pair.
                let q = <$bits>::from(quadrant);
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

            #[inline(always)]
            fn same_bits(self, other: Self) -> bool {
                self.to_bits() == other.to_bits()
            }

            #[inline(always)]
            fn sqrt(self) -> Self {
                <$f>::sqrt(self)
            }

            #[inline(always)]
            fn as_f32s($v: &[Self]) -> Option<&[f32]> {
                $as_f32s
            }

            #[inline(always)]
            fn ln(x: Self) -> Self {
                // x = 2^k m with m in [1, 2), then m halved (and k raised) when m > sqrt 2, so
                // that m lies in [sqrt(1/2), sqrt 2] and f = m - 1 is exact (Sterbenz).
                const MANTISSA: $bits = (1 << $mant) - 1;
                const ONE_BITS: $bits = ($bias as $bits) << $mant;
                let bits = x.to_bits();
                let exponent = (bits >> $mant) as i64 - $bias;
                let m = <$f>::from_bits((bits & MANTISSA) | ONE_BITS);
                let big = m > std::f64::consts::SQRT_2 as $f;
                let m = if big { 0.5 * m } else { m };
                let k = (if big { exponent + 1 } else { exponent }) as $f;
                // ln m = 2 atanh(s) = 2s + 2s z (1/3 + z/5 + ...), s = f / (2 + f), z = s^2.
                let f = m - 1.0;
                let s = f / (2.0 + f);
                let z = s * s;
                let mut p: $f = 0.0;
                $( p = p * z + $l; )*
                let ln_m = 2.0 * s + 2.0 * s * (z * p);
                (k * $ln2_hi + ln_m) + k * $ln2_lo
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
    ],
    // 1/23, 1/21, ..., 1/3 (highest first): truncation below 1e-19 on |s| <= 0.172.
    ln_poly = [
        1.0 / 23.0,
        1.0 / 21.0,
        1.0 / 19.0,
        1.0 / 17.0,
        1.0 / 15.0,
        1.0 / 13.0,
        1.0 / 11.0,
        1.0 / 9.0,
        1.0 / 7.0,
        1.0 / 5.0,
        1.0 / 3.0
    ],
    as_f32s = (v => {
        let _ = v;
        None
    })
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
    cos_poly = [-1.0 / 3_628_800.0, 1.0 / 40_320.0, -1.0 / 720.0, 1.0 / 24.0],
    // 1/11, ..., 1/3 (highest first).
    ln_poly = [1.0 / 11.0, 1.0 / 9.0, 1.0 / 7.0, 1.0 / 5.0, 1.0 / 3.0],
    as_f32s = (v => Some(v))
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

/// `atan x` by IEEE operations alone, so that every SIMD path gives the same bits: `|x|` is
/// folded into [0, 1] by `atan x = π/2 − atan(1/x)`, halved three times by
/// `atan t = 2 atan(t / (1 + √(1 + t²)))` to |t| ≤ tan(π/32) < 0.0985, and summed by the
/// Taylor series to t¹⁷, whose next term is below 1e-18. NaN gives NaN and ±∞ gives ±π/2.
#[inline(always)]
pub fn atan<F: Real>(x: F) -> F {
    let one = F::ONE;
    let a = x.abs();
    let fold = a > one;
    let mut t = if fold { one / a } else { a };
    for _ in 0..3 {
        t = t / (one + (one + t * t).sqrt());
    }
    let z = t * t;
    let mut p = F::ZERO;
    for k in (1..=8).rev() {
        let term = F::from_f64(if k % 2 == 0 { 1.0 } else { -1.0 } / (2 * k + 1) as f64);
        p = p * z + term;
    }
    let r = F::from_f64(8.0) * (t + t * (z * p));
    let r = if fold {
        F::from_f64(std::f64::consts::FRAC_PI_2) - r
    } else {
        r
    };
    if x < F::ZERO { -r } else { r }
}

/// A vector width the kernels are compiled for, as a proof that this CPU can run it.
///
/// A value can only be made by [`SimdPath::detect`], [`SimdPath::supported`],
/// [`SimdPath::from_name`] or [`SimdPath::baseline`], each of which checks the CPU's features
/// first, so no safe code can hand the kernels a width the CPU lacks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SimdPath(Width);

/// The widths. `SimdPath`'s field is private to this module, so a path cannot be written
/// down unchecked anywhere else.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Width {
    /// The baseline of the target: SSE2 on x86-64 (two f64 lanes).
    Baseline,
    /// AVX2: four f64 or eight f32 lanes.
    Avx2,
    /// AVX-512F/DQ: eight f64 or sixteen f32 lanes.
    Avx512,
}

impl Width {
    const ALL: [Width; 3] = [Width::Baseline, Width::Avx2, Width::Avx512];

    fn name(self) -> &'static str {
        match self {
            Width::Baseline => "baseline",
            Width::Avx2 => "avx2",
            Width::Avx512 => "avx512",
        }
    }

    fn is_supported(self) -> bool {
        match self {
            Width::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Width::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Width::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512dq")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// Why [`SimdPath::from_name`] refused a name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SimdPathError {
    /// No path has this name.
    Unknown(String),
    /// The path exists but this CPU cannot run it.
    Unsupported(&'static str),
}

impl std::fmt::Display for SimdPathError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let runs = SimdPath::supported()
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", ");
        match self {
            SimdPathError::Unknown(name) => write!(
                f,
                "unknown SIMD path {name:?}: the paths are {} (this CPU runs {runs})",
                SimdPath::NAMES.join(", ")
            ),
            SimdPathError::Unsupported(name) => {
                write!(f, "this CPU cannot run the {name} path (it runs {runs})")
            }
        }
    }
}

impl std::error::Error for SimdPathError {}

impl SimdPath {
    /// The names of every path, narrowest first, whether or not this CPU runs them.
    pub const NAMES: [&'static str; 3] = ["baseline", "avx2", "avx512"];

    /// The baseline path, which every CPU of the target runs.
    pub fn baseline() -> SimdPath {
        SimdPath(Width::Baseline)
    }

    /// The name `run.json` records and `--simd` accepts.
    pub fn name(self) -> &'static str {
        self.0.name()
    }

    /// The path called `name`, if it exists and this CPU can run it.
    pub fn from_name(name: &str) -> Result<SimdPath, SimdPathError> {
        let width = Width::ALL
            .into_iter()
            .find(|w| w.name() == name)
            .ok_or_else(|| SimdPathError::Unknown(name.to_string()))?;
        if !width.is_supported() {
            return Err(SimdPathError::Unsupported(width.name()));
        }
        Ok(SimdPath(width))
    }

    /// The paths this CPU can run, narrowest first.
    pub fn supported() -> Vec<SimdPath> {
        Width::ALL
            .into_iter()
            .filter(|w| w.is_supported())
            .map(SimdPath)
            .collect()
    }

    /// The widest path this CPU can run.
    pub fn detect() -> SimdPath {
        SimdPath::supported()
            .last()
            .copied()
            .unwrap_or_else(SimdPath::baseline)
    }
}

/// Calls `$body` compiled for the [`SimdPath`] `$path`.
///
/// Each arm is a separate function carrying its own `#[target_feature]`, so the
/// `#[inline(always)]` element functions inside `$body` are vectorised at that width. The
/// closure carrying `$body` into the arm is itself `#[inline(always)]`: a large closure that
/// the inliner declined would be compiled without the arm's features, at the baseline width.
macro_rules! dispatch {
    ($path:expr, || $body:expr) => {{
        let path: $crate::lanes::SimdPath = $path;
        match path.width() {
            #[cfg(target_arch = "x86_64")]
            $crate::lanes::Width::Avx512 => {
                $crate::lanes::dispatch_on!(path, "avx512f,avx512dq", $body)
            }
            #[cfg(target_arch = "x86_64")]
            $crate::lanes::Width::Avx2 => $crate::lanes::dispatch_on!(path, "avx2", $body),
            _ => $body,
        }
    }};
}

/// One arm of [`dispatch!`]: `$body` compiled with the target features `$features` (a
/// literal per function, hence a macro).
macro_rules! dispatch_on {
    ($path:expr, $features:literal, $body:expr) => {{
        #[target_feature(enable = $features)]
        fn run<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // A `SimdPath` names a width only after feature detection found it (see its
        // constructors), so this holds; checking again costs one cached load per call.
        assert!($path.runs_here(), "a SimdPath was made for another CPU");
        #[expect(unsafe_code, reason = "calling a #[target_feature] function")]
        // SAFETY: the CPU has the features of this arm, as the assertion above checks.
        let out = unsafe {
            run(
                #[inline(always)]
                || $body,
            )
        };
        out
    }};
}
pub(crate) use dispatch;
pub(crate) use dispatch_on;

impl SimdPath {
    /// The arm of [`dispatch!`] this path takes.
    pub(crate) fn width(self) -> Width {
        self.0
    }

    /// Whether this CPU reports the features of this path.
    pub(crate) fn runs_here(self) -> bool {
        self.0.is_supported()
    }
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

    #[test]
    fn ln_is_within_two_ulp_of_std_on_the_unit_interval() {
        let mut worst = (0, 0);
        for x in points(400_000, 0.0, 1.0).chain(points(1000, 0.0, 1e-300)) {
            let x = x.max(f64::MIN_POSITIVE);
            worst.0 = worst.0.max(ulps64(<f64 as Real>::ln(x), x.ln()));
            let y = (x as f32).max(f32::MIN_POSITIVE);
            worst.1 = worst.1.max(ulps32(<f32 as Real>::ln(y), y.ln()));
        }
        eprintln!("worst {worst:?} ulp");
        assert!(worst.0 <= 2 && worst.1 <= 2, "worst {worst:?} ulp");
        assert_eq!(<f64 as Real>::ln(1.0), 0.0);
        assert_eq!(<f32 as Real>::ln(1.0), 0.0);
    }

    /// Beyond the unit interval too: the `Power` field takes the log of distances from its
    /// least core, 1e-30, to far across a world.
    #[test]
    fn ln_is_within_two_ulp_of_std_from_1e_minus_30_to_1e12() {
        let mut worst = (0, 0);
        for e in points(200_000, -30.0, 12.0) {
            let x = 10f64.powf(e);
            worst.0 = worst.0.max(ulps64(<f64 as Real>::ln(x), x.ln()));
            let y = x as f32;
            worst.1 = worst.1.max(ulps32(<f32 as Real>::ln(y), y.ln()));
        }
        assert!(worst.0 <= 2 && worst.1 <= 2, "worst {worst:?} ulp");
    }

    #[test]
    fn atan_matches_std_in_both_precisions() {
        let mut worst = (0f64, 0f64);
        for x in points(20_001, -40.0, 40.0).chain([0.0, 1.0, -1.0, 1e-300, 1e300]) {
            let e64 = (atan(x) - x.atan()).abs();
            let x32 = x as f32;
            let e32 = f64::from((atan(x32) - x32.atan()).abs());
            worst = (worst.0.max(e64), worst.1.max(e32));
        }
        assert!(worst.0 <= 4.5e-16, "f64: {:e}", worst.0);
        assert!(worst.1 <= 2.5e-7, "f32: {:e}", worst.1);
        assert!(atan(f64::NAN).is_nan());
        assert_eq!(atan(f64::INFINITY), std::f64::consts::FRAC_PI_2);
        assert_eq!(atan(-0.0f64), 0.0);
    }

    #[test]
    fn simd_paths_are_checked_before_they_exist() {
        assert_eq!(SimdPath::from_name("baseline"), Ok(SimdPath::baseline()));
        assert_eq!(
            SimdPath::from_name("sse9"),
            Err(SimdPathError::Unknown("sse9".into()))
        );
        for name in SimdPath::NAMES {
            match SimdPath::from_name(name) {
                Ok(path) => assert!(path.runs_here() && SimdPath::supported().contains(&path)),
                Err(e) => assert_eq!(e, SimdPathError::Unsupported(name)),
            }
        }
        assert!(SimdPath::detect().runs_here());
    }

    #[inline(always)]
    fn both<F: Real>(e: &mut [F; 64], s: &mut [F; 64], c: &mut [F; 64]) {
        sin_cos_lanes(e, s, c);
        exp_lanes(e);
        for x in e.iter_mut() {
            *x = F::ln(*x);
        }
    }

    /// Every path computes the same bits for the same inputs.
    fn lanes_on<F: Real>(path: SimdPath, xs: &[F]) -> Vec<F> {
        let mut out = Vec::new();
        for chunk in xs.chunks_exact(64) {
            let mut e: [F; 64] = chunk.try_into().unwrap();
            let (mut s, mut c) = ([F::ZERO; 64], [F::ZERO; 64]);
            dispatch!(path, || both(&mut e, &mut s, &mut c));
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
        let base64 = lanes_on(SimdPath::baseline(), &xs64);
        let base32 = lanes_on(SimdPath::baseline(), &xs32);
        // Element by element, the scalar function gives the same bits as any lane loop.
        for (i, chunk) in xs64.chunks_exact(64).enumerate() {
            for (j, &x) in chunk.iter().enumerate() {
                let element = <f64 as Real>::ln(<f64 as Real>::exp(x));
                assert_eq!(element.to_bits(), base64[i * 192 + j].to_bits());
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
