//! The covariance propagation `P ← F P Fᵀ + Q` of [`super::Eskf::predict`] on
//! the 5 × 5 grid of 3 × 3 blocks of the packed triangle.
//!
//! A block is held as its three columns, each padded to four lanes ([`B3`]):
//! a column of an off-diagonal block is three consecutive numbers of the
//! packed triangle, and a block product is, per output column, three
//! column-times-scalar terms over four lanes. That form vectorises: compiled
//! for AVX (chosen at run time, [`propagate`]) every column operation is one
//! 256-bit instruction, compiled for the x86-64 baseline two 128-bit ones.
//! Both are the same source with the same order of operations and no fused
//! multiply-add, so they give bit-identical results (tested).
//!
//! Which blocks change: `F = I + A·dt` is the identity but for `F₀₁ = dt·I`,
//! `F₁₂ = [w]×` with `w = −dt R f`, `F₁₃ = F₂₄ = −dt R`; `M = F P` changes
//! block rows 0, 1, 2 only and `M Fᵀ` block columns 0, 1, 2 only, so of the
//! fifteen upper blocks nine are recomputed from eighteen 3 × 3 products and
//! the bias blocks are copied (plus `Q`). Diagonal blocks keep their upper
//! triangle, so `P` stays exactly symmetric.

use super::{PackedCov, at, tri};
use nalgebra::{Matrix3, Vector3};

/// A 3 × 3 block as three columns of four lanes (the fourth is padding, 0).
#[derive(Clone, Copy)]
struct B3([[f64; 4]; 3]);

impl B3 {
    #[inline(always)]
    fn from_matrix(m: &Matrix3<f64>) -> Self {
        B3([0, 1, 2].map(|c| [m[(0, c)], m[(1, c)], m[(2, c)], 0.0]))
    }

    /// `[w]×`.
    #[inline(always)]
    fn skew(w: &Vector3<f64>) -> Self {
        B3([[0.0, w.z, -w.y, 0.0], [-w.z, 0.0, w.x, 0.0], [w.y, -w.x, 0.0, 0.0]])
    }

    /// Block `(i, j)`, `i ≤ j`, of the packed triangle.
    #[inline(always)]
    fn load(p: &PackedCov, i: usize, j: usize) -> Self {
        let mut b = B3([[0.0; 4]; 3]);
        for c in 0..3 {
            if i < j {
                let k = tri(3 * j + c) + 3 * i;
                b.0[c][..3].copy_from_slice(&p.0[k..k + 3]);
            } else {
                for r in 0..3 {
                    b.0[c][r] = p.0[at(3 * i + r, 3 * j + c)];
                }
            }
        }
        b
    }

    /// Store as block `(i, j)`, `i ≤ j` (of a diagonal block, the upper triangle).
    #[inline(always)]
    fn store(&self, p: &mut PackedCov, i: usize, j: usize) {
        for c in 0..3 {
            let k = tri(3 * j + c) + 3 * i;
            let rows = if i < j { 3 } else { c + 1 };
            p.0[k..k + rows].copy_from_slice(&self.0[c][..rows]);
        }
    }

    #[inline(always)]
    fn transpose(&self) -> Self {
        let a = &self.0;
        B3([0, 1, 2].map(|c| [a[0][c], a[1][c], a[2][c], 0.0]))
    }

    /// `self + s · b`.
    #[inline(always)]
    fn add_scaled(&self, b: &B3, s: f64) -> Self {
        let mut out = *self;
        for c in 0..3 {
            for l in 0..4 {
                out.0[c][l] += b.0[c][l] * s;
            }
        }
        out
    }

    /// `self + a b`.
    #[inline(always)]
    fn add_mm(&self, a: &B3, b: &B3) -> Self {
        // column j of a b: Σₖ a[:, k] b(k, j)
        self.add_terms(a, |j, k| b.0[j][k])
    }

    /// `self + a bᵀ`.
    #[inline(always)]
    fn add_mmt(&self, a: &B3, b: &B3) -> Self {
        // column j of a bᵀ: Σₖ a[:, k] b(j, k)
        self.add_terms(a, |j, k| b.0[k][j])
    }

    /// `self + Σₖ a[:, k] s(j, k)` for every column `j`, the three terms summed
    /// first, left to right, then added to `self`.
    #[inline(always)]
    fn add_terms(&self, a: &B3, s: impl Fn(usize, usize) -> f64) -> Self {
        let a = &a.0;
        let mut out = *self;
        for (j, col) in out.0.iter_mut().enumerate() {
            let (s0, s1, s2) = (s(j, 0), s(j, 1), s(j, 2));
            for (l, x) in col.iter_mut().enumerate() {
                *x += a[0][l] * s0 + a[1][l] * s1 + a[2][l] * s2;
            }
        }
        out
    }

    /// `self + x` on the diagonal.
    #[inline(always)]
    fn add_diag(mut self, x: f64) -> Self {
        for k in 0..3 {
            self.0[k][k] += x;
        }
        self
    }
}

/// Process noise of one step: the variances added to the diagonals of the
/// velocity, attitude, accelerometer-bias and gyro-bias blocks.
#[derive(Clone, Copy)]
pub(super) struct StepNoise {
    pub v: f64,
    pub theta: f64,
    pub acc_bias: f64,
    pub gyr_bias: f64,
}

/// `P ← F P Fᵀ + Q` for `F₁₂ = [w12]×` and `F₁₃ = F₂₄ = fr`, on the fastest
/// code path this CPU has (the results are the same on every path).
#[inline]
pub(super) fn propagate(cov: &mut PackedCov, w12: &Vector3<f64>, fr: &Matrix3<f64>, dt: f64, q: StepNoise) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        let (s, fr) = (skew_columns(w12), columns(fr));
        // SAFETY: `avx2::propagate` needs AVX2, which was just detected.
        #[allow(unsafe_code)]
        unsafe {
            avx2::propagate(cov, &s, &fr, dt, q)
        };
        return;
    }
    propagate_body(cov, w12, fr, dt, q);
}

/// A 3 × 3 matrix by columns, `m[c][r]`.
type Cols = [[f64; 3]; 3];

fn columns(m: &Matrix3<f64>) -> Cols {
    [0, 1, 2].map(|c| [m[(0, c)], m[(1, c)], m[(2, c)]])
}

fn skew_columns(w: &Vector3<f64>) -> Cols {
    [[0.0, w.z, -w.y], [-w.z, 0.0, w.x], [w.y, -w.x, 0.0]]
}

/// [`propagate_body`] with AVX2 intrinsics: a block column is one 256-bit
/// vector (lane 3 is never stored), every product term one multiply of a
/// column by a broadcast element, summed in the same order as
/// [`B3::add_terms`] and without fused multiply-adds, so the results are bit
/// for bit those of the baseline path (tested). LLVM's own vectorisation of
/// the baseline source under AVX2 kept most of it scalar (measured 270 ns
/// against 311 ns per predict step for the baseline; this: see
/// docs/navigation.md).
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::{Cols, PackedCov, StepNoise, at, tri};
    use std::arch::x86_64::*;

    /// A block as three column vectors.
    type V3 = [__m256d; 3];

    /// Element `(r, c)` of block `(bi, bj)` of the symmetric matrix.
    #[inline(always)]
    fn el(p: &PackedCov, bi: usize, bj: usize, r: usize, c: usize) -> &f64 {
        &p.0[at(3 * bi + r, 3 * bj + c)]
    }

    /// Block `(i, j)`, `i ≤ j`, as column vectors.
    #[target_feature(enable = "avx2")]
    fn load(p: &PackedCov, i: usize, j: usize) -> V3 {
        let mut v = [_mm256_setzero_pd(); 3];
        for (c, vc) in v.iter_mut().enumerate() {
            *vc = if i < j {
                // three elements of the column and, in lane 3, the next number of the
                // triangle (never stored); k + 4 ≤ 118 for every off-diagonal block
                let k = tri(3 * j + c) + 3 * i;
                let x = &p.0[k..k + 4];
                // SAFETY: reads the 4 numbers of `x`, whose length the slicing checked.
                unsafe { _mm256_loadu_pd(x.as_ptr()) }
            } else {
                _mm256_set_pd(0.0, *el(p, i, j, 2, c), *el(p, i, j, 1, c), *el(p, i, j, 0, c))
            };
        }
        v
    }

    /// Store as block `(i, j)`, `i ≤ j` (of a diagonal block, the upper triangle).
    #[target_feature(enable = "avx2")]
    fn store(v: &V3, p: &mut PackedCov, i: usize, j: usize) {
        for (c, vc) in v.iter().enumerate() {
            let k = tri(3 * j + c) + 3 * i;
            let rows = if i < j { 3 } else { c + 1 };
            // the lanes below `rows` (sign bit set) are written, the others not
            const MASKS: [[i64; 4]; 4] = [[0, 0, 0, 0], [-1, 0, 0, 0], [-1, -1, 0, 0], [-1, -1, -1, 0]];
            // SAFETY: reads the 4 numbers of one row of `MASKS`.
            let mask = unsafe { _mm256_loadu_si256(MASKS[rows].as_ptr().cast()) };
            let x = &mut p.0[k..k + rows];
            // SAFETY: writes the first `rows` numbers at `x`, whose length the
            // slicing checked; the masked lanes are neither read nor written.
            unsafe { _mm256_maskstore_pd(x.as_mut_ptr(), mask, *vc) };
        }
    }

    /// `out + (a₀ s₀ + a₁ s₁) + a₂ s₂`, the order of the baseline's `add_terms`.
    #[target_feature(enable = "avx2")]
    fn terms(out: __m256d, a: &V3, s0: &f64, s1: &f64, s2: &f64) -> __m256d {
        let t = _mm256_add_pd(
            _mm256_mul_pd(a[0], _mm256_broadcast_sd(s0)),
            _mm256_mul_pd(a[1], _mm256_broadcast_sd(s1)),
        );
        _mm256_add_pd(out, _mm256_add_pd(t, _mm256_mul_pd(a[2], _mm256_broadcast_sd(s2))))
    }

    /// `out + a b` with `b` block `(bi, bj)` of `p`.
    #[target_feature(enable = "avx2")]
    fn add_mm_p(out: &V3, a: &V3, p: &PackedCov, bi: usize, bj: usize) -> V3 {
        let e = |r, c| el(p, bi, bj, r, c);
        [0, 1, 2].map(|j| terms(out[j], a, e(0, j), e(1, j), e(2, j)))
    }

    /// `out + a bᵀ` with `b` block `(bi, bj)` of `p`.
    #[target_feature(enable = "avx2")]
    fn add_mmt_p(out: &V3, a: &V3, p: &PackedCov, bi: usize, bj: usize) -> V3 {
        let e = |r, c| el(p, bi, bj, r, c);
        [0, 1, 2].map(|j| terms(out[j], a, e(j, 0), e(j, 1), e(j, 2)))
    }

    /// `out + a bᵀ` with `b` given by columns.
    #[target_feature(enable = "avx2")]
    fn add_mmt(out: &V3, a: &V3, b: &Cols) -> V3 {
        [0, 1, 2].map(|j| terms(out[j], a, &b[0][j], &b[1][j], &b[2][j]))
    }

    /// `a + s b`.
    #[target_feature(enable = "avx2")]
    fn add_scaled(a: &V3, b: &V3, s: f64) -> V3 {
        let s = _mm256_set1_pd(s);
        [0, 1, 2].map(|c| _mm256_add_pd(a[c], _mm256_mul_pd(b[c], s)))
    }

    /// `a + x` on the diagonal.
    #[target_feature(enable = "avx2")]
    fn add_diag(a: &V3, x: f64) -> V3 {
        [
            _mm256_add_pd(a[0], _mm256_set_pd(0.0, 0.0, 0.0, x)),
            _mm256_add_pd(a[1], _mm256_set_pd(0.0, 0.0, x, 0.0)),
            _mm256_add_pd(a[2], _mm256_set_pd(0.0, x, 0.0, 0.0)),
        ]
    }

    #[target_feature(enable = "avx2")]
    fn vectors(m: &Cols) -> V3 {
        m.map(|c| _mm256_set_pd(0.0, c[2], c[1], c[0]))
    }

    /// `P ← F P Fᵀ + Q`, the blocks as in [`super::propagate_body`].
    #[target_feature(enable = "avx2")]
    pub(super) fn propagate(cov: &mut PackedCov, s: &Cols, fr: &Cols, dt: f64, q: StepNoise) {
        let p: &PackedCov = cov;
        let b = |i, j| load(p, i, j);
        let (p00, p01, p02, p03, p04) = (b(0, 0), b(0, 1), b(0, 2), b(0, 3), b(0, 4));
        let (p11, p12, p13, p14) = (b(1, 1), b(1, 2), b(1, 3), b(1, 4));
        let (p22, p23, p24) = (b(2, 2), b(2, 3), b(2, 4));
        let (p33, p44) = (b(3, 3), b(4, 4));
        let (sv, frv) = (vectors(s), vectors(fr));
        // p01ᵀ: its columns are the rows of p01
        let p01t =
            [0, 1, 2].map(|c| _mm256_set_pd(0.0, *el(p, 0, 1, c, 2), *el(p, 0, 1, c, 1), *el(p, 0, 1, c, 0)));
        let m00 = add_scaled(&p00, &p01t, dt);
        let m01 = add_scaled(&p01, &p11, dt);
        let m02 = add_scaled(&p02, &p12, dt);
        let m03 = add_scaled(&p03, &p13, dt);
        let m04 = add_scaled(&p04, &p14, dt);
        let m11 = add_mmt_p(&add_mmt_p(&p11, &sv, p, 1, 2), &frv, p, 1, 3);
        let m12 = add_mmt_p(&add_mm_p(&p12, &sv, p, 2, 2), &frv, p, 2, 3);
        let m13 = add_mm_p(&add_mm_p(&p13, &sv, p, 2, 3), &frv, p, 3, 3);
        let m14 = add_mm_p(&add_mm_p(&p14, &sv, p, 2, 4), &frv, p, 3, 4);
        let m22 = add_mmt_p(&p22, &frv, p, 2, 4);
        let m23 = add_mmt_p(&p23, &frv, p, 3, 4);
        let m24 = add_mm_p(&p24, &frv, p, 4, 4);
        let n00 = add_scaled(&m00, &m01, dt);
        let n01 = add_mmt(&add_mmt(&m01, &m02, s), &m03, fr);
        let n02 = add_mmt(&m02, &m04, fr);
        let n11 = add_diag(&add_mmt(&add_mmt(&m11, &m12, s), &m13, fr), q.v);
        let n12 = add_mmt(&m12, &m14, fr);
        let n22 = add_diag(&add_mmt(&m22, &m24, fr), q.theta);
        let n33 = add_diag(&p33, q.acc_bias);
        let n44 = add_diag(&p44, q.gyr_bias);
        store(&n00, cov, 0, 0);
        store(&n01, cov, 0, 1);
        store(&n02, cov, 0, 2);
        store(&m03, cov, 0, 3);
        store(&m04, cov, 0, 4);
        store(&n11, cov, 1, 1);
        store(&n12, cov, 1, 2);
        store(&m13, cov, 1, 3);
        store(&m14, cov, 1, 4);
        store(&n22, cov, 2, 2);
        store(&m23, cov, 2, 3);
        store(&m24, cov, 2, 4);
        store(&n33, cov, 3, 3);
        store(&n44, cov, 4, 4);
    }
}

/// The baseline code path (also the reference the others are tested against).
#[inline(always)]
fn propagate_body(cov: &mut PackedCov, w12: &Vector3<f64>, fr: &Matrix3<f64>, dt: f64, q: StepNoise) {
    let b = |i: usize, j: usize| B3::load(cov, i, j);
    let (p00, p01, p02, p03, p04) = (b(0, 0), b(0, 1), b(0, 2), b(0, 3), b(0, 4));
    let (p11, p12, p13, p14) = (b(1, 1), b(1, 2), b(1, 3), b(1, 4));
    let (p22, p23, p24) = (b(2, 2), b(2, 3), b(2, 4));
    let (p33, p34, p44) = (b(3, 3), b(3, 4), b(4, 4));
    let s = B3::skew(w12);
    let fr = B3::from_matrix(fr);
    // M = F P, the blocks that M Fᵀ reads
    let m00 = p00.add_scaled(&p01.transpose(), dt);
    let m01 = p01.add_scaled(&p11, dt);
    let m02 = p02.add_scaled(&p12, dt);
    let m03 = p03.add_scaled(&p13, dt);
    let m04 = p04.add_scaled(&p14, dt);
    let m11 = p11.add_mmt(&s, &p12).add_mmt(&fr, &p13);
    let m12 = p12.add_mm(&s, &p22).add_mmt(&fr, &p23);
    let m13 = p13.add_mm(&s, &p23).add_mm(&fr, &p33);
    let m14 = p14.add_mm(&s, &p24).add_mm(&fr, &p34);
    let m22 = p22.add_mmt(&fr, &p24);
    let m23 = p23.add_mmt(&fr, &p34);
    let m24 = p24.add_mm(&fr, &p44);
    // P' = M Fᵀ + Q, upper blocks
    let n00 = m00.add_scaled(&m01, dt);
    let n01 = m01.add_mmt(&m02, &s).add_mmt(&m03, &fr);
    let n02 = m02.add_mmt(&m04, &fr);
    let n11 = m11.add_mmt(&m12, &s).add_mmt(&m13, &fr).add_diag(q.v);
    let n12 = m12.add_mmt(&m14, &fr);
    let n22 = m22.add_mmt(&m24, &fr).add_diag(q.theta);
    let n33 = p33.add_diag(q.acc_bias);
    let n44 = p44.add_diag(q.gyr_bias);
    n00.store(cov, 0, 0);
    n01.store(cov, 0, 1);
    n02.store(cov, 0, 2);
    m03.store(cov, 0, 3);
    m04.store(cov, 0, 4);
    n11.store(cov, 1, 1);
    n12.store(cov, 1, 2);
    m13.store(cov, 1, 3);
    m14.store(cov, 1, 4);
    n22.store(cov, 2, 2);
    m23.store(cov, 2, 3);
    m24.store(cov, 2, 4);
    n33.store(cov, 3, 3);
    n44.store(cov, 4, 4);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx_path_is_bit_identical_to_the_baseline() {
        if !std::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: only the baseline path exists here");
            return;
        }
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..50 {
            let mut a = PackedCov(std::array::from_fn(|_| rnd()));
            let mut b = a;
            let w = Vector3::new(rnd(), rnd(), rnd()) * 0.01;
            let fr = Matrix3::from_fn(|_, _| rnd() * 0.01);
            let q = StepNoise {
                v: rnd().abs(),
                theta: rnd().abs(),
                acc_bias: rnd().abs(),
                gyr_bias: rnd().abs(),
            };
            propagate_body(&mut a, &w, &fr, 0.0025, q);
            // SAFETY: AVX2 was detected above.
            #[allow(unsafe_code)]
            unsafe {
                avx2::propagate(&mut b, &skew_columns(&w), &columns(&fr), 0.0025, q)
            };
            let (a, b) = (a.0.map(f64::to_bits), b.0.map(f64::to_bits));
            assert_eq!(a, b);
        }
    }
}
