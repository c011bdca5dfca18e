//! A query's contact terms for `f32` on AVX2, written with intrinsics.
//!
//! The portable kernel ([`super::rounds`]) computes every lane's term with all of its cases
//! (coincident centres, the run's ends, the body itself, which candidates come after it),
//! and the compiler's vector code for it spends more on those than on the distances. This
//! kernel computes the same terms, eight sorted places to a register, with the cases taken
//! out of the lanes:
//!
//! - chunks inside the run that do not hold the body are computed without masks, and count
//!   the contacts after the body by chunk (a chunk wholly after it, or wholly before);
//! - a pair whose centres coincide (or lie at a NaN distance) is not computed at all: the
//!   kernel notes it and reports the body as not done, and the caller computes that body
//!   with the portable kernel, which parts such pairs by id.
//!
//! Every other lane performs exactly the portable kernel's IEEE operations in the same order
//! (the offset and its minimum image, `d² = dx·dx + dy·dy`, the tests against `(rᵢ + rⱼ)²`
//! and 0, `√d²`, `0.5·(rr − d)/d`, `(−dx)·s`), adds its term to the same lane's sum in the
//! same order, and adds +0 where the portable kernel adds +0. So the sums have the same bits,
//! which the tests of [`super::rounds`] check against the portable kernel.

#![expect(
    unsafe_code,
    reason = "AVX2 intrinsics: unaligned loads and a target-feature call"
)]

use crate::lanes::{SimdPath, Width};
use std::arch::x86_64::*;

/// Proof that the CPU runs AVX2, for the kernel's calls.
#[derive(Clone, Copy)]
pub(super) struct Avx2(());

impl Avx2 {
    /// The kernel where the simulation runs the AVX2 or the AVX-512 path (a CPU with
    /// AVX-512 has AVX2), checked against the CPU.
    pub(super) fn on(path: SimdPath) -> Option<Avx2> {
        let wide = matches!(path.width(), Width::Avx2 | Width::Avx512);
        (wide && std::arch::is_x86_feature_detected!("avx2")).then_some(Avx2(()))
    }

    /// Adds the terms of the runs of sorted places `lo..hi` of `q`'s columns, in order, on
    /// `q`'s body to `sums`; `false` where a lane of a run holds a pair with coincident
    /// centres or at a NaN distance, or where places do not fit in `i32`; `sums` are then
    /// unspecified.
    #[inline]
    pub(super) fn add_runs(self, sums: &mut Sums, q: &Query<'_>, runs: &[(u32, u32)]) -> bool {
        // SAFETY: an `Avx2` is made only where the CPU reports AVX2 (`Avx2::on`).
        unsafe { add_runs(sums, q, runs) }
    }
}

/// A body's sums in its eight lanes, as [`super::rounds`] keeps them.
#[derive(Clone, Copy, Default)]
pub(super) struct Sums {
    pub(super) sx: [f32; 8],
    pub(super) sy: [f32; 8],
    /// Candidates touching the body.
    pub(super) near: [u32; 8],
    /// Those of them after it in the index.
    pub(super) later: [u32; 8],
}

/// The columns a body's query reads, and the body.
pub(super) struct Query<'a> {
    pub(super) x: &'a [f32],
    pub(super) y: &'a [f32],
    pub(super) radius: &'a [f32],
    /// The body's centre, radius and sorted place.
    pub(super) p: [f32; 2],
    pub(super) r: f32,
    pub(super) slot: usize,
    /// The world's period and half period where the offsets need minimum images.
    pub(super) image: Option<([f32; 2], [f32; 2])>,
}

/// Eight values of `v` from place `a`.
#[target_feature(enable = "avx2")]
#[inline]
fn load(v: &[f32], a: usize) -> __m256 {
    let chunk: &[f32; 8] = v[a..a + 8].try_into().expect("eight places");
    // SAFETY: `chunk` is eight readable `f32`; the load needs no alignment.
    unsafe { _mm256_loadu_ps(chunk.as_ptr()) }
}

/// Eight values of `v` from place `a`; where `masked` (as the last chunk of the columns
/// always is), those past the end are zeros, outside the run.
#[target_feature(enable = "avx2")]
#[inline]
fn column(v: &[f32], a: usize, masked: bool) -> __m256 {
    if masked && a + 8 > v.len() {
        let mut padded = [0.0; 8];
        padded[..v.len() - a].copy_from_slice(&v[a..]);
        load(&padded, 0)
    } else {
        load(v, a)
    }
}

/// `bounds::near_image` of each lane of `d`, the period being `size` and its half `high`
/// (`low` = −`high`): `(d − (d > high ? size : 0)) + (d < low ? size : −0)`.
#[target_feature(enable = "avx2")]
#[inline]
fn near_image(d: __m256, size: __m256, high: __m256, low: __m256) -> __m256 {
    let down = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(d, high), size);
    let up = _mm256_blendv_ps(
        _mm256_set1_ps(-0.0),
        size,
        _mm256_cmp_ps::<_CMP_LT_OQ>(d, low),
    );
    _mm256_add_ps(_mm256_sub_ps(d, down), up)
}

#[target_feature(enable = "avx2")]
fn add_runs(sums: &mut Sums, q: &Query<'_>, runs: &[(u32, u32)]) -> bool {
    const L: usize = 8;
    let n = q.x.len();
    // Places, and the end of the last chunk, in `i32`.
    let fits =
        |&(lo, hi): &(u32, u32)| lo <= hi && (hi as usize).div_ceil(L) <= i32::MAX as usize / L;
    if !runs.iter().all(fits) || q.y.len() != n || q.radius.len() != n || q.slot >= n {
        return false;
    }
    let vec = |v: [f32; 8]| load(&v, 0);
    let mut sx = vec(sums.sx);
    let mut sy = vec(sums.sy);
    let ints = |v: [u32; 8]| _mm256_castps_si256(vec(v.map(f32::from_bits)));
    let (mut near_n, mut later_n) = (ints(sums.near), ints(sums.later));
    let (px, py, pr) = (
        _mm256_set1_ps(q.p[0]),
        _mm256_set1_ps(q.p[1]),
        _mm256_set1_ps(q.r),
    );
    let (half, zero, sign) = (
        _mm256_set1_ps(0.5),
        _mm256_setzero_ps(),
        _mm256_set1_ps(-0.0),
    );
    let image = q.image.map(|(size, half)| {
        let s = size.map(|v| _mm256_set1_ps(v));
        let h = half.map(|v| _mm256_set1_ps(v));
        (s, h, h.map(|v| _mm256_xor_ps(v, sign)))
    });
    let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let vslot = _mm256_set1_epi32(q.slot as i32);
    // Lanes touching with coincident centres or at a NaN distance.
    let mut odd = zero;
    // One chunk from sorted place `a` (a multiple of eight): `mask` for a chunk that reaches
    // outside the run or may hold the body, else `later` for one wholly after the body.
    let mut chunk = |a: usize, mask: bool, later: bool, vlo: __m256i, vhi: __m256i| {
        let mut dx = _mm256_sub_ps(column(q.x, a, mask), px);
        let mut dy = _mm256_sub_ps(column(q.y, a, mask), py);
        if let Some((size, high, low)) = image {
            dx = near_image(dx, size[0], high[0], low[0]);
            dy = near_image(dy, size[1], high[1], low[1]);
        }
        let rr = _mm256_add_ps(pr, column(q.radius, a, mask));
        let d2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
        let mut near = _mm256_cmp_ps::<_CMP_NGE_UQ>(d2, _mm256_mul_ps(rr, rr));
        let j = _mm256_add_epi32(_mm256_set1_epi32(a as i32), iota);
        if mask {
            let within =
                _mm256_andnot_si256(_mm256_cmpgt_epi32(vlo, j), _mm256_cmpgt_epi32(vhi, j));
            let other = _mm256_andnot_si256(_mm256_cmpeq_epi32(j, vslot), within);
            near = _mm256_and_ps(near, _mm256_castsi256_ps(other));
        }
        let apart = _mm256_and_ps(near, _mm256_cmp_ps::<_CMP_GT_OQ>(d2, zero));
        let d = _mm256_sqrt_ps(d2);
        let s = _mm256_div_ps(_mm256_mul_ps(half, _mm256_sub_ps(rr, d)), d);
        let tx = _mm256_mul_ps(_mm256_xor_ps(dx, sign), s);
        let ty = _mm256_mul_ps(_mm256_xor_ps(dy, sign), s);
        sx = _mm256_add_ps(sx, _mm256_and_ps(apart, tx));
        sy = _mm256_add_ps(sy, _mm256_and_ps(apart, ty));
        odd = _mm256_or_ps(odd, _mm256_andnot_ps(apart, near));
        let near = _mm256_castps_si256(near);
        // A true lane is -1: subtracting counts it.
        near_n = _mm256_sub_epi32(near_n, near);
        if mask {
            let after = _mm256_cmpgt_epi32(j, vslot);
            later_n = _mm256_sub_epi32(later_n, _mm256_and_si256(after, near));
        } else if later {
            later_n = _mm256_sub_epi32(later_n, near);
        }
    };
    let own = q.slot / L * L;
    for &(lo, hi) in runs {
        let (lo, hi) = (lo as usize, hi as usize);
        let (vlo, vhi) = (_mm256_set1_epi32(lo as i32), _mm256_set1_epi32(hi as i32));
        // Chunks before `inner` reach below the run, those from `outer` above it; the chunk
        // of the body's own place is masked too.
        let (inner, outer, end) = (lo.div_ceil(L) * L, hi / L * L, hi.div_ceil(L) * L);
        let mut a = lo - lo % L;
        while a < end {
            if a < inner || a >= outer || a == own {
                chunk(a, true, false, vlo, vhi);
                a += L;
                continue;
            }
            let stop = if own > a && own < outer { own } else { outer };
            let later = a > own;
            while a < stop {
                chunk(a, false, later, vlo, vhi);
                a += L;
            }
        }
    }
    let store = |v: __m256| {
        let mut out = [0.0f32; 8];
        // SAFETY: `out` is eight writable `f32`; the store needs no alignment.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), v) };
        out
    };
    sums.sx = store(sx);
    sums.sy = store(sy);
    sums.near = store(_mm256_castsi256_ps(near_n)).map(f32::to_bits);
    sums.later = store(_mm256_castsi256_ps(later_n)).map(f32::to_bits);
    _mm256_testz_ps(odd, odd) == 1
}
