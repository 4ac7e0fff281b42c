//! The hot loops: hidden-layer dot products in `f32` and the transfer functions
//! in `f64`, written so LLVM vectorises them.
//!
//! Weights are `hpad` rows of `stride` floats (`stride` = taps·channels rounded up
//! to a multiple of [`LANES`], zero padded; `hpad` = H rounded up to [`ROWS`]).
//! A window is `stride` contiguous floats, oldest tap first.
//!
//! The same generic code is compiled twice: once for the build's baseline target
//! (SSE2 on x86-64) and, on x86-64, once more inside `#[target_feature(enable =
//! "avx2,fma")]` functions chosen at run time when the CPU has them. That is where
//! this module needs `unsafe`: calling a `target_feature` function is only sound
//! on a CPU that has the features, which [`Kernel::detect`] checks once. The
//! kernel bodies themselves are safe Rust (slices, bounds-checked indexing).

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

/// Fused `a·b + c`, one rounding; only used where the FMA feature is enabled.
#[cfg(target_arch = "x86_64")]
struct Fused;
#[cfg(target_arch = "x86_64")]
impl Madd for Fused {
    #[inline(always)]
    fn madd(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

#[inline(always)]
fn hsum(v: &[f32; LANES]) -> f32 {
    ((v[0] + v[4]) + (v[1] + v[5])) + ((v[2] + v[6]) + (v[3] + v[7]))
}

/// `z[r] = w[r]·x` for every padded row: one window, [`ROWS`] rows at a time,
/// one accumulator vector per row.
#[inline(always)]
fn step_generic<M: Madd>(w: &[f32], stride: usize, x: &[f32], z: &mut [f32]) {
    let x = &x[..stride];
    for (wg, zg) in w.chunks_exact(ROWS * stride).zip(z.chunks_exact_mut(ROWS)) {
        let mut acc = [[0f32; LANES]; ROWS];
        for (i, xc) in x.chunks_exact(LANES).enumerate() {
            let o = i * LANES;
            for (r, a) in acc.iter_mut().enumerate() {
                let wc = &wg[r * stride + o..r * stride + o + LANES];
                for l in 0..LANES {
                    a[l] = M::madd(wc[l], xc[l], a[l]);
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
/// samples share each load.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn batch_generic<M: Madd>(
    w: &[f32],
    stride: usize,
    hpad: usize,
    p: &[f32],
    cp: usize,
    n: usize,
    z: &mut [f32],
) {
    let full = n / BATCH_T * BATCH_T;
    let mut t0 = 0;
    while t0 < full {
        let xs: [&[f32]; BATCH_T] = std::array::from_fn(|j| &p[(t0 + j) * cp..(t0 + j) * cp + stride]);
        for (g, wg) in w.chunks_exact(BATCH_ROWS * stride).enumerate() {
            let mut acc = [[[0f32; LANES]; BATCH_T]; BATCH_ROWS];
            for i in 0..stride / LANES {
                let o = i * LANES;
                let xc: [&[f32]; BATCH_T] = std::array::from_fn(|j| &xs[j][o..o + LANES]);
                for (r, ar) in acc.iter_mut().enumerate() {
                    let wc = &wg[r * stride + o..r * stride + o + LANES];
                    for (a, xj) in ar.iter_mut().zip(xc.iter()) {
                        for l in 0..LANES {
                            a[l] = M::madd(wc[l], xj[l], a[l]);
                        }
                    }
                }
            }
            for (r, ar) in acc.iter().enumerate() {
                for (j, a) in ar.iter().enumerate() {
                    z[(t0 + j) * hpad + g * BATCH_ROWS + r] = hsum(a);
                }
            }
        }
        t0 += BATCH_T;
    }
    for t in full..n {
        step_generic::<M>(w, stride, &p[t * cp..t * cp + stride], &mut z[t * hpad..(t + 1) * hpad]);
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    //! The AVX2+FMA instantiations. `unsafe` only because calling a
    //! `#[target_feature]` function requires the caller to guarantee the CPU
    //! features; [`super::Kernel::detect`] established that before any
    //! [`super::Kernel::Avx2Fma`] exists.
    use super::*;

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn step(w: &[f32], stride: usize, x: &[f32], z: &mut [f32]) {
        step_generic::<Fused>(w, stride, x, z)
    }

    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn batch(
        w: &[f32],
        stride: usize,
        hpad: usize,
        p: &[f32],
        cp: usize,
        n: usize,
        z: &mut [f32],
    ) {
        batch_generic::<Fused>(w, stride, hpad, p, cp, n, z)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn activate(f: super::super::Transfer, z: &mut [f64]) {
        super::activate_generic(f, z)
    }

    /// Dispatch helpers: sound because `Kernel::Avx2Fma` is only constructed by
    /// `Kernel::detect` after `is_x86_feature_detected!("avx2")` and `("fma")`.
    pub(super) fn step_checked(w: &[f32], stride: usize, x: &[f32], z: &mut [f32]) {
        // SAFETY: see the function comment: the CPU has AVX2 and FMA.
        unsafe { step(w, stride, x, z) }
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn batch_checked(
        w: &[f32],
        stride: usize,
        hpad: usize,
        p: &[f32],
        cp: usize,
        n: usize,
        z: &mut [f32],
    ) {
        // SAFETY: the CPU has AVX2 and FMA (see `step_checked`).
        unsafe { batch(w, stride, hpad, p, cp, n, z) }
    }

    pub(super) fn activate_checked(f: super::super::Transfer, z: &mut [f64]) {
        // SAFETY: the CPU has AVX2 and FMA (see `step_checked`).
        unsafe { activate(f, z) }
    }
}

/// Hidden sums of one window (`x.len() ≥ stride`, `z.len() = hpad`).
#[inline]
pub(crate) fn step(kernel: Kernel, w: &[f32], stride: usize, x: &[f32], z: &mut [f32]) {
    match kernel {
        Kernel::Portable => step_generic::<Split>(w, stride, x, z),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::step_checked(w, stride, x, z),
    }
}

/// Hidden sums of `n` windows `cp` floats apart (`p.len() ≥ (n−1)·cp + stride`).
#[allow(clippy::too_many_arguments)] // a kernel: plain slices and sizes
pub(crate) fn batch(
    kernel: Kernel,
    w: &[f32],
    stride: usize,
    hpad: usize,
    p: &[f32],
    cp: usize,
    n: usize,
    z: &mut [f32],
) {
    match kernel {
        Kernel::Portable => batch_generic::<Split>(w, stride, hpad, p, cp, n, z),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::batch_checked(w, stride, hpad, p, cp, n, z),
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
        let variants = [Kernel::Portable, Kernel::detect()];
        for k in variants {
            batch(k, &w, stride, hpad, &p, 2, n, &mut zb);
            for t in 0..n {
                step(k, &w, stride, &p[t * 2..], &mut zs);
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
