//! The hot loops: hidden-layer dot products in `f32` and the transfer functions
//! in `f64`, written so LLVM vectorises them.
//!
//! Weights are `hpad` rows of `stride` floats (`stride` = taps·channels rounded up
//! to a multiple of [`LANES`], zero padded; `hpad` = H rounded up to [`ROWS`]).
//! A window is `stride` contiguous floats, oldest tap first.
//!
//! Two variants: portable safe Rust for the build's baseline target (SSE2 on
//! x86-64), and on x86-64 an AVX2+FMA variant chosen at run time when the CPU
//! has it (module `avx2`, the one place of the crate that needs `unsafe`; its
//! comment says why). The transfer functions are the same safe code compiled
//! inside a `#[target_feature]` function.

/// Floats per vector chunk (one AVX register).
pub(crate) const LANES: usize = 8;
/// Hidden rows per group of the single-sample kernel.
pub(crate) const ROWS: usize = 8;
/// Hidden rows per group of the batch kernel.
const BATCH_ROWS: usize = 4;
/// Samples per group of the batch kernel.
const BATCH_T: usize = 3;

/// Which compiled variant runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kernel {
    /// The build's baseline instruction set.
    Portable,
    /// AVX2 + FMA (x86-64), detected at run time.
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
}

impl Kernel {
    /// The fastest variant this CPU runs.
    pub(crate) fn detect() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return Kernel::Avx2Fma;
            }
        }
        Kernel::Portable
    }
}

/// Multiply-add, fused where the variant has FMA.
trait Madd {
    fn madd(a: f32, b: f32, c: f32) -> f32;
}

/// `a·b + c` with two roundings (no FMA instruction: `mul_add` would call libm).
struct Split;
impl Madd for Split {
    #[inline(always)]
    fn madd(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

#[inline(always)]
fn hsum(v: &[f32; LANES]) -> f32 {
    ((v[0] + v[4]) + (v[1] + v[5])) + ((v[2] + v[6]) + (v[3] + v[7]))
}

/// One chunk of [`LANES`] weights for each of `R` rows: the unit the kernels
/// stream through, so the inner loops index fixed-size arrays only.
pub(crate) type Block<const R: usize> = [[f32; LANES]; R];

/// Lay out `hpad × stride` row-major weights as `hpad/R` groups of
/// `stride/LANES` blocks (group-major, then chunk).
pub(crate) fn blocks<const R: usize>(w: &[f32], hpad: usize, stride: usize) -> Vec<Block<R>> {
    let chunks = stride / LANES;
    let mut out = vec![[[0f32; LANES]; R]; hpad / R * chunks];
    for (g, group) in out.chunks_exact_mut(chunks).enumerate() {
        for (i, b) in group.iter_mut().enumerate() {
            for (r, lane) in b.iter_mut().enumerate() {
                let o = (g * R + r) * stride + i * LANES;
                lane.copy_from_slice(&w[o..o + LANES]);
            }
        }
    }
    out
}

#[inline(always)]
fn lanes(x: &[f32]) -> &[f32; LANES] {
    // `x` comes from `chunks_exact(LANES)`: the conversion cannot fail and
    // compiles to nothing; the fallback only keeps this panic-free.
    const ZERO: [f32; LANES] = [0.0; LANES];
    x.try_into().unwrap_or(&ZERO)
}

/// `z[r] = w[r]·x` for every padded row: one window, [`ROWS`] rows at a time,
/// one accumulator vector per row.
#[inline(always)]
fn step_generic<M: Madd>(w: &[Block<ROWS>], stride: usize, x: &[f32], z: &mut [f32]) {
    let chunks = stride / LANES;
    let x = &x[..stride];
    for (wg, zg) in w.chunks_exact(chunks).zip(z.chunks_exact_mut(ROWS)) {
        let mut acc = [[0f32; LANES]; ROWS];
        for (xc, b) in x.chunks_exact(LANES).zip(wg) {
            let xc = lanes(xc);
            for (a, wr) in acc.iter_mut().zip(b) {
                for l in 0..LANES {
                    a[l] = M::madd(wr[l], xc[l], a[l]);
                }
            }
        }
        for (zr, a) in zg.iter_mut().zip(acc.iter()) {
            *zr = hsum(a);
        }
    }
}

/// Hidden sums for `n` consecutive windows of `p` that start `cp` floats apart:
/// `z[t·hpad + r] = w[r]·p[t·cp ..][..stride]`. [`BATCH_ROWS`] rows × [`BATCH_T`]
/// samples share each load. `ws` is the [`ROWS`] layout for the tail samples.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn batch_generic<M: Madd>(
    wb: &[Block<BATCH_ROWS>],
    ws: &[Block<ROWS>],
    stride: usize,
    hpad: usize,
    p: &[f32],
    cp: usize,
    n: usize,
    z: &mut [f32],
) {
    let chunks = stride / LANES;
    let full = n / BATCH_T * BATCH_T;
    let mut t0 = 0;
    while t0 < full {
        let x0 = &p[t0 * cp..t0 * cp + stride];
        let x1 = &p[(t0 + 1) * cp..(t0 + 1) * cp + stride];
        let x2 = &p[(t0 + 2) * cp..(t0 + 2) * cp + stride];
        let zt = &mut z[t0 * hpad..(t0 + BATCH_T) * hpad];
        for (g, wg) in wb.chunks_exact(chunks).enumerate() {
            let mut acc = [[[0f32; LANES]; BATCH_T]; BATCH_ROWS];
            for (((c0, c1), c2), b) in
                x0.chunks_exact(LANES).zip(x1.chunks_exact(LANES)).zip(x2.chunks_exact(LANES)).zip(wg)
            {
                let xs = [lanes(c0), lanes(c1), lanes(c2)];
                for (ar, wr) in acc.iter_mut().zip(b) {
                    for (a, xj) in ar.iter_mut().zip(xs) {
                        for l in 0..LANES {
                            a[l] = M::madd(wr[l], xj[l], a[l]);
                        }
                    }
                }
            }
            for (r, ar) in acc.iter().enumerate() {
                for (j, a) in ar.iter().enumerate() {
                    zt[j * hpad + g * BATCH_ROWS + r] = hsum(a);
                }
            }
        }
        t0 += BATCH_T;
    }
    for t in full..n {
        step_generic::<M>(ws, stride, &p[t * cp..t * cp + stride], &mut z[t * hpad..(t + 1) * hpad]);
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    //! AVX2+FMA kernels with `core::arch` intrinsics. Written by hand because
    //! LLVM's SLP vectoriser turns the portable multi-row loops inside out
    //! (broadcasting inputs and gathering weights across rows), which measured
    //! 10× slower than this. `unsafe` for two reasons only: the intrinsics and
    //! the `#[target_feature]` functions may only run on a CPU with AVX2 and FMA,
    //! which [`super::Kernel::detect`] checked before any
    //! [`super::Kernel::Avx2Fma`] exists; and unaligned vector loads read through
    //! a pointer, always from a slice of exactly [`LANES`] floats (a
    //! `chunks_exact(LANES)` item or a `[f32; LANES]`).
    use super::*;
    use std::arch::x86_64::*;

    #[inline(always)]
    unsafe fn load(x: &[f32; LANES]) -> __m256 {
        // SAFETY: reads the 8 floats of `x`.
        unsafe { _mm256_loadu_ps(x.as_ptr()) }
    }

    #[inline(always)]
    unsafe fn hsum(v: __m256) -> f32 {
        // SAFETY: register-only intrinsics; AVX2 is present (module comment).
        unsafe {
            let s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
            let s = _mm_add_ps(s, _mm_movehl_ps(s, s));
            let s = _mm_add_ss(s, _mm_shuffle_ps::<1>(s, s));
            _mm_cvtss_f32(s)
        }
    }

    /// `R` rows (the first `R` of each block) against one window.
    #[inline(always)]
    unsafe fn step_rows<const R: usize>(wg: &[Block<ROWS>], x: &[f32], zg: &mut [f32]) {
        // SAFETY: AVX2+FMA present (caller); loads only through `load` (8 floats).
        unsafe {
            let mut acc = [_mm256_setzero_ps(); R];
            for (xc, b) in x.chunks_exact(LANES).zip(wg) {
                let xv = load(lanes(xc));
                for (a, wr) in acc.iter_mut().zip(b) {
                    *a = _mm256_fmadd_ps(load(wr), xv, *a);
                }
            }
            for (zr, a) in zg.iter_mut().zip(acc) {
                *zr = hsum(a);
            }
        }
    }

    /// Hidden sums of the first `h` rows (the padding rows are left alone).
    #[target_feature(enable = "avx2,fma")]
    unsafe fn step(w: &[Block<ROWS>], h: usize, stride: usize, x: &[f32], z: &mut [f32]) {
        let chunks = stride / LANES;
        let x = &x[..stride];
        for (g, (wg, zg)) in w.chunks_exact(chunks).zip(z.chunks_exact_mut(ROWS)).enumerate() {
            // SAFETY: AVX2+FMA present.
            unsafe {
                match h.saturating_sub(g * ROWS).min(ROWS) {
                    8 => step_rows::<8>(wg, x, zg),
                    7 => step_rows::<7>(wg, x, zg),
                    6 => step_rows::<6>(wg, x, zg),
                    5 => step_rows::<5>(wg, x, zg),
                    4 => step_rows::<4>(wg, x, zg),
                    3 => step_rows::<3>(wg, x, zg),
                    2 => step_rows::<2>(wg, x, zg),
                    1 => step_rows::<1>(wg, x, zg),
                    _ => {}
                }
            }
        }
    }

    /// `R` rows (the first `R` of each block) against [`BATCH_T`] windows;
    /// `z[j·hpad + r]` receives window `j`, row `r`.
    #[inline(always)]
    unsafe fn batch_rows<const R: usize>(
        wg: &[Block<BATCH_ROWS>],
        xs: [&[f32]; BATCH_T],
        hpad: usize,
        z: &mut [f32],
    ) {
        // SAFETY: AVX2+FMA present (caller); loads only through `load` (8 floats).
        unsafe {
            let mut acc = [[_mm256_setzero_ps(); BATCH_T]; R];
            for (((c0, c1), c2), b) in xs[0]
                .chunks_exact(LANES)
                .zip(xs[1].chunks_exact(LANES))
                .zip(xs[2].chunks_exact(LANES))
                .zip(wg)
            {
                let xv = [load(lanes(c0)), load(lanes(c1)), load(lanes(c2))];
                for (ar, wr) in acc.iter_mut().zip(b) {
                    let wv = load(wr);
                    for (a, x) in ar.iter_mut().zip(xv) {
                        *a = _mm256_fmadd_ps(wv, x, *a);
                    }
                }
            }
            for (r, ar) in acc.iter().enumerate() {
                for (j, a) in ar.iter().enumerate() {
                    z[j * hpad + r] = hsum(*a);
                }
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn batch(w: &Weights, p: &[f32], cp: usize, n: usize, z: &mut [f32]) {
        let (stride, hpad) = (w.stride, w.hpad);
        let chunks = stride / LANES;
        let full = n / BATCH_T * BATCH_T;
        let mut t0 = 0;
        while t0 < full {
            let x0 = &p[t0 * cp..t0 * cp + stride];
            let x1 = &p[(t0 + 1) * cp..(t0 + 1) * cp + stride];
            let x2 = &p[(t0 + 2) * cp..(t0 + 2) * cp + stride];
            let zt = &mut z[t0 * hpad..(t0 + BATCH_T) * hpad];
            for (g, wg) in w.batch.chunks_exact(chunks).enumerate() {
                let zg = &mut zt[g * BATCH_ROWS..];
                // SAFETY: AVX2+FMA present.
                unsafe {
                    match w.h.saturating_sub(g * BATCH_ROWS).min(BATCH_ROWS) {
                        4 => batch_rows::<4>(wg, [x0, x1, x2], hpad, zg),
                        3 => batch_rows::<3>(wg, [x0, x1, x2], hpad, zg),
                        2 => batch_rows::<2>(wg, [x0, x1, x2], hpad, zg),
                        1 => batch_rows::<1>(wg, [x0, x1, x2], hpad, zg),
                        _ => {}
                    }
                }
            }
            t0 += BATCH_T;
        }
        for t in full..n {
            // SAFETY: as above.
            unsafe {
                step(&w.step, w.h, stride, &p[t * cp..t * cp + stride], &mut z[t * hpad..(t + 1) * hpad])
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn activate(f: super::super::Transfer, z: &mut [f64]) {
        super::activate_generic(f, z)
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn hidden(f: super::super::Transfer, z: &mut [f32], b: &[f32]) {
        super::hidden_generic(f, z, b)
    }

    pub(super) fn hidden_checked(f: super::super::Transfer, z: &mut [f32], b: &[f32]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { hidden(f, z, b) }
    }

    // Dispatch helpers: sound because `Kernel::Avx2Fma` is only constructed by
    // `Kernel::detect` after `is_x86_feature_detected!("avx2")` and `("fma")`.

    pub(super) fn step_checked(w: &Weights, x: &[f32], z: &mut [f32]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { step(&w.step, w.h, w.stride, x, z) }
    }

    pub(super) fn batch_checked(w: &Weights, p: &[f32], cp: usize, n: usize, z: &mut [f32]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { batch(w, p, cp, n, z) }
    }

    pub(super) fn activate_checked(f: super::super::Transfer, z: &mut [f64]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { activate(f, z) }
    }
}

/// Hidden sums of one window (`x.len() ≥ stride`, `z.len() = hpad`).
#[inline]
pub(crate) fn step(kernel: Kernel, w: &Weights, x: &[f32], z: &mut [f32]) {
    match kernel {
        Kernel::Portable => step_generic::<Split>(&w.step, w.stride, x, z),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::step_checked(w, x, z),
    }
}

/// Hidden sums of `n` windows `cp` floats apart (`p.len() ≥ (n−1)·cp + stride`).
pub(crate) fn batch(kernel: Kernel, w: &Weights, p: &[f32], cp: usize, n: usize, z: &mut [f32]) {
    match kernel {
        Kernel::Portable => batch_generic::<Split>(&w.batch, &w.step, w.stride, w.hpad, p, cp, n, z),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::batch_checked(w, p, cp, n, z),
    }
}

/// Hidden weights in both kernel layouts.
#[derive(Debug, Clone)]
pub(crate) struct Weights {
    /// Row stride in floats (multiple of [`LANES`]).
    pub(crate) stride: usize,
    /// Hidden rows.
    pub(crate) h: usize,
    /// Padded hidden rows (multiple of [`ROWS`]).
    pub(crate) hpad: usize,
    /// [`ROWS`]-row blocks for the single-sample kernel.
    pub(crate) step: Vec<Block<ROWS>>,
    /// [`BATCH_ROWS`]-row blocks for the batch kernel.
    pub(crate) batch: Vec<Block<BATCH_ROWS>>,
}

impl Weights {
    /// From `hpad × stride` row-major weights.
    pub(crate) fn new(w: &[f32], h: usize, hpad: usize, stride: usize) -> Weights {
        Weights {
            stride,
            h,
            hpad,
            step: blocks::<ROWS>(w, hpad, stride),
            batch: blocks::<BATCH_ROWS>(w, hpad, stride),
        }
    }
}

/// Apply an elementwise transfer function to a layer in place, vectorised.
#[inline]
pub(crate) fn activate(kernel: Kernel, f: super::Transfer, z: &mut [f64]) {
    match kernel {
        Kernel::Portable => activate_generic(f, z),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::activate_checked(f, z),
    }
}

/// Hidden layer: `z ← f(z + b)` for each `b.len()`-sized row of `z`, in `f32`.
#[inline]
pub(crate) fn hidden(kernel: Kernel, f: super::Transfer, z: &mut [f32], b: &[f32]) {
    match kernel {
        Kernel::Portable => hidden_generic(f, z, b),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::hidden_checked(f, z, b),
    }
}

#[inline(always)]
fn hidden_generic(f: super::Transfer, z: &mut [f32], b: &[f32]) {
    use super::Transfer;
    for row in z.chunks_exact_mut(b.len()) {
        for (v, bi) in row.iter_mut().zip(b) {
            *v += bi;
        }
        match f {
            Transfer::Tansig => row.iter_mut().for_each(|v| *v = tanh_f32(*v)),
            Transfer::Logsig => row.iter_mut().for_each(|v| *v = 0.5 * tanh_f32(0.5 * *v) + 0.5),
            Transfer::Purelin => {}
            Transfer::Hardlims => row.iter_mut().for_each(|v| *v = if *v >= 0.0 { 1.0 } else { -1.0 }),
            Transfer::Softmax => {
                let mut d: [f64; 1] = [0.0];
                // not reachable: validation allows softmax in the output layer only
                f.apply(&mut d);
            }
        }
    }
}

/// `tanh` in `f32` as a rational function (the minimax approximation Eigen and
/// TensorFlow use: odd degree-13 numerator, even degree-6 denominator, clamped at
/// ±7.9053), absolute error below 1e-6; vectorises (no libm call, one division).
/// NaN in → NaN out.
#[inline(always)]
pub(crate) fn tanh_f32(x: f32) -> f32 {
    const A1: f32 = 4.893_524_5e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_672e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347e-4;
    const B6: f32 = 1.198_258_4e-6;
    let x = x.clamp(-7.905_311, 7.905_311);
    let x2 = x * x;
    let mut p = A13;
    p = p * x2 + A11;
    p = p * x2 + A9;
    p = p * x2 + A7;
    p = p * x2 + A5;
    p = p * x2 + A3;
    p = p * x2 + A1;
    let mut q = B6;
    q = q * x2 + B4;
    q = q * x2 + B2;
    q = q * x2 + B0;
    x * p / q
}

#[inline(always)]
fn activate_generic(f: super::Transfer, z: &mut [f64]) {
    use super::Transfer;
    match f {
        Transfer::Tansig => z.iter_mut().for_each(|v| *v = tanh_fast(*v)),
        Transfer::Logsig => z.iter_mut().for_each(|v| *v = logsig_fast(*v)),
        Transfer::Purelin => {}
        Transfer::Hardlims => z.iter_mut().for_each(|v| *v = if *v >= 0.0 { 1.0 } else { -1.0 }),
        Transfer::Softmax => f.apply(z),
    }
}

/// Branch-free `exp` for `|x| ≤ 708`, relative error below 1e-14 (Cody–Waite
/// reduction `x = k·ln2 + r`, degree-11 Taylor polynomial, `2^k` from the
/// exponent bits), NaN in → NaN out. Vectorises (no libm call).
#[inline(always)]
pub(crate) fn exp_fast(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5·2^52: adding it rounds to an integer
    let x = x.clamp(-708.0, 708.0); // NaN stays NaN
    let t = x * LOG2E + SHIFT;
    let kf = t - SHIFT;
    let k = (t.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let mut p = 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    let scale = f64::from_bits((k.wrapping_add(1023) << 52) as u64);
    p * scale
}

/// `tansig(n) = 2/(1+e^(−2n)) − 1`, absolute error ~1e-15.
#[inline(always)]
pub(crate) fn tanh_fast(n: f64) -> f64 {
    let n = n.clamp(-30.0, 30.0);
    1.0 - 2.0 / (exp_fast(2.0 * n) + 1.0)
}

/// `logsig(n) = 1/(1+e^(−n))`.
#[inline(always)]
pub(crate) fn logsig_fast(n: f64) -> f64 {
    1.0 / (1.0 + exp_fast(-n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_transcendentals_match_libm() {
        let mut worst_exp: f64 = 0.0;
        let mut worst_tanh: f64 = 0.0;
        let mut worst_logsig: f64 = 0.0;
        for i in -200_000..=200_000 {
            let x = i as f64 * 3.5e-3;
            worst_exp = worst_exp.max(((exp_fast(x) - x.exp()) / x.exp()).abs());
            worst_tanh = worst_tanh.max((tanh_fast(x) - x.tanh()).abs());
            worst_logsig = worst_logsig.max((logsig_fast(x) - 1.0 / (1.0 + (-x).exp())).abs());
        }
        assert!(worst_exp < 1e-14, "exp {worst_exp}");
        assert!(worst_tanh < 1e-14, "tanh {worst_tanh}");
        assert!(worst_logsig < 1e-14, "logsig {worst_logsig}");
        let mut worst_f32: f64 = 0.0;
        for i in -400_000..=400_000 {
            let x = i as f32 * 5e-5;
            worst_f32 = worst_f32.max((tanh_f32(x) as f64 - (x as f64).tanh()).abs());
        }
        assert!(worst_f32 < 1e-6, "tanh_f32 {worst_f32}");
        assert_eq!(tanh_f32(100.0), 1.0);
        assert!(tanh_f32(f32::NAN).is_nan());
        assert!(exp_fast(f64::NAN).is_nan());
        assert!(tanh_fast(f64::NAN).is_nan());
        assert_eq!(tanh_fast(1e300), 1.0);
        assert_eq!(tanh_fast(-1e300), -1.0);
    }

    #[test]
    fn kernels_agree() {
        let stride = 3 * LANES;
        let hpad = ROWS;
        let w: Vec<f32> = (0..hpad * stride).map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0).collect();
        let p: Vec<f32> = (0..(7 * 2 + stride)).map(|i| ((i * 13 % 17) as f32 - 8.0) / 8.0).collect();
        let n = 8;
        let mut zb = vec![0f32; n * hpad];
        let mut zs = vec![0f32; hpad];
        let wts = Weights::new(&w, hpad, hpad, stride);
        let variants = [Kernel::Portable, Kernel::detect()];
        for k in variants {
            batch(k, &wts, &p, 2, n, &mut zb);
            for t in 0..n {
                step(k, &wts, &p[t * 2..], &mut zs);
                for r in 0..hpad {
                    let exact: f64 =
                        (0..stride).map(|i| w[r * stride + i] as f64 * p[t * 2 + i] as f64).sum();
                    assert!((zs[r] as f64 - exact).abs() < 1e-5, "{k:?} step t={t} r={r}");
                    assert!((zb[t * hpad + r] as f64 - exact).abs() < 1e-5, "{k:?} batch t={t} r={r}");
                }
            }
        }
    }
}
