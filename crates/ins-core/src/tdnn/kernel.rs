//! The hot loops: hidden-layer dot products, bias + transfer function and the
//! output layer, written so one sample costs little more than its multiply-adds.
//!
//! Weights are `hpad` rows of `stride` floats (`stride` = frames·channels
//! rounded up to a multiple of [`LANES`], zero padded; `hpad` = H rounded up to
//! [`ROWS`]), stored in 32-byte aligned [`Chunk`]s, [`ROWS`] (single sample) or
//! [`BATCH_ROWS`] (batch) rows interleaved chunk by chunk, so the kernel streams
//! through them in order. A window is `stride` contiguous floats, oldest frame
//! first.
//!
//! Why rows × chunks and not "broadcast one input, FMA into 16 hidden lanes":
//! on the CPU these figures come from (AMD EPYC, Zen-1 style: a 256-bit FMA
//! issues as two 128-bit halves, one per cycle; two 128-bit loads per cycle), a
//! row-major FMA with a memory operand needs exactly the load bandwidth the FMA
//! unit consumes, while the broadcast form needs 1.5× more loads and measured
//! 20 % slower in a micro-benchmark (2.39 vs 2.98 ymm-FMA/ns). The 8 row sums of
//! a group are folded into one vector with a `hadd` tree (10 instructions, not 8
//! horizontal sums).
//!
//! Two variants: portable safe Rust for the build's baseline target (SSE2 on
//! x86-64), and on x86-64 an AVX2+FMA variant chosen at run time when the CPU
//! has it (module `avx2`, the one place of the crate that needs `unsafe`; its
//! comment says why).

use super::fft::{FftConv, FftScratch};

/// Floats per vector chunk (one AVX register).
pub(crate) const LANES: usize = 8;
/// Hidden rows per group of the single-sample kernel (`hpad` is a multiple).
pub(crate) const ROWS: usize = 8;
/// Rows of the single-sample kernel's wide group: with 9 to 15 hidden rows
/// (the thesis' 15) one group holds them all, 15 accumulators and the input
/// chunk filling the 16 AVX registers, so each input chunk is loaded once.
const WIDE: usize = 16;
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

/// [`LANES`] floats, 32-byte aligned (an aligned 256-bit load never splits a
/// cache line).
#[repr(C, align(32))]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Chunk(pub(crate) [f32; LANES]);

/// One chunk of [`LANES`] weights for each of `R` rows: the unit the kernels
/// stream through, so the inner loops index fixed-size arrays only.
pub(crate) type Block<const R: usize> = [Chunk; R];

/// Lay out `hpad × stride` row-major weights as `hpad/R` groups of
/// `stride/LANES` blocks (group-major, then chunk).
fn blocks<const R: usize>(w: &[f32], hpad: usize, stride: usize) -> Vec<Block<R>> {
    let chunks = stride / LANES;
    let mut out = vec![[Chunk::default(); R]; hpad / R * chunks];
    for (g, group) in out.chunks_exact_mut(chunks).enumerate() {
        for (i, b) in group.iter_mut().enumerate() {
            for (r, lane) in b.iter_mut().enumerate() {
                let o = (g * R + r) * stride + i * LANES;
                lane.0.copy_from_slice(&w[o..o + LANES]);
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

#[inline(always)]
fn hsum(v: &[f32; LANES]) -> f32 {
    ((v[0] + v[4]) + (v[1] + v[5])) + ((v[2] + v[6]) + (v[3] + v[7]))
}

/// Hidden-layer weights of one window shape in both kernel layouts.
#[derive(Debug, Clone)]
pub(crate) struct Weights {
    /// Row stride in floats (multiple of [`LANES`]).
    pub(crate) stride: usize,
    /// Rows that carry weights (the rest of `hpad` is zero).
    pub(crate) h: usize,
    /// Padded rows (multiple of [`ROWS`]).
    pub(crate) hpad: usize,
    /// [`ROWS`]-row blocks for the single-sample kernel.
    step: Vec<Block<ROWS>>,
    /// One [`WIDE`]-row group for the AVX2 single-sample kernel when
    /// `ROWS < h < WIDE` (empty otherwise).
    wide: Vec<Block<WIDE>>,
    /// [`BATCH_ROWS`]-row blocks for the batch kernel.
    batch: Vec<Block<BATCH_ROWS>>,
}

impl Weights {
    /// From `hpad × stride` row-major weights.
    pub(crate) fn new(w: &[f32], h: usize, hpad: usize, stride: usize) -> Weights {
        Weights {
            stride,
            h,
            hpad,
            step: blocks::<ROWS>(w, hpad, stride),
            wide: if h > ROWS && h < WIDE { blocks::<WIDE>(w, WIDE, stride) } else { Vec::new() },
            batch: blocks::<BATCH_ROWS>(w, hpad, stride),
        }
    }

    /// Rows of group `g` (of `rows` rows each) that carry weights.
    #[inline(always)]
    fn live(&self, g: usize, rows: usize) -> usize {
        self.h.saturating_sub(g * rows).min(rows)
    }
}

/// `z[r] = w[r]·x` for every padded row: one window, [`ROWS`] rows at a time,
/// one accumulator vector per row.
#[inline(always)]
fn step_generic(w: &Weights, x: &[f32], z: &mut [f32]) {
    let chunks = w.stride / LANES;
    let x = &x[..w.stride];
    for (wg, zg) in w.step.chunks_exact(chunks).zip(z.chunks_exact_mut(ROWS)) {
        let mut acc = [[0f32; LANES]; ROWS];
        for (xc, b) in x.chunks_exact(LANES).zip(wg) {
            let xc = lanes(xc);
            for (a, wr) in acc.iter_mut().zip(b) {
                for l in 0..LANES {
                    a[l] += wr.0[l] * xc[l];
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
/// samples share each load; the tail samples run the single-sample kernel.
fn batch_generic(w: &Weights, p: &[f32], cp: usize, n: usize, z: &mut [f32]) {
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
            let mut acc = [[[0f32; LANES]; BATCH_T]; BATCH_ROWS];
            for (((c0, c1), c2), b) in
                x0.chunks_exact(LANES).zip(x1.chunks_exact(LANES)).zip(x2.chunks_exact(LANES)).zip(wg)
            {
                let xs = [lanes(c0), lanes(c1), lanes(c2)];
                for (ar, wr) in acc.iter_mut().zip(b) {
                    for (a, xj) in ar.iter_mut().zip(xs) {
                        for l in 0..LANES {
                            a[l] += wr.0[l] * xj[l];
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
        step_generic(w, &p[t * cp..t * cp + stride], &mut z[t * hpad..(t + 1) * hpad]);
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
    //! [`super::Kernel::Avx2Fma`] exists; and vector loads and stores go through
    //! a pointer, always into a slice of exactly as many floats as the
    //! instruction moves (a `chunks_exact(LANES)` item, a `[f32; LANES]`, a
    //! [`super::Chunk`], or a sub-slice whose length the slice indexing checked).
    use super::*;
    use std::arch::x86_64::*;

    #[inline(always)]
    unsafe fn load(x: &[f32; LANES]) -> __m256 {
        // SAFETY: reads the 8 floats of `x`.
        unsafe { _mm256_loadu_ps(x.as_ptr()) }
    }

    #[inline(always)]
    unsafe fn load_w(c: &Chunk) -> __m256 {
        // SAFETY: reads the 8 floats of `c`, which is 32-byte aligned.
        unsafe { _mm256_load_ps(c.0.as_ptr()) }
    }

    #[inline(always)]
    unsafe fn store(z: &mut [f32], v: __m256) {
        let z = &mut z[..LANES];
        // SAFETY: writes the 8 floats of `z` (the slicing above checked the length).
        unsafe { _mm256_storeu_ps(z.as_mut_ptr(), v) }
    }

    #[inline(always)]
    unsafe fn store4(z: &mut [f32], v: __m128) {
        let z = &mut z[..4];
        // SAFETY: writes the 4 floats of `z` (the slicing above checked the length).
        unsafe { _mm_storeu_ps(z.as_mut_ptr(), v) }
    }

    /// The 8 horizontal sums of `v[0..8]`, in order, as one vector.
    #[inline(always)]
    unsafe fn reduce8(v: [__m256; 8]) -> __m256 {
        // SAFETY: register-only intrinsics; AVX2 is present (module comment).
        unsafe {
            let t0 = _mm256_hadd_ps(v[0], v[1]);
            let t1 = _mm256_hadd_ps(v[2], v[3]);
            let t2 = _mm256_hadd_ps(v[4], v[5]);
            let t3 = _mm256_hadd_ps(v[6], v[7]);
            // [s0 s1 s2 s3 | s0' s1' s2' s3']: low and high halves of rows 0..4
            let u0 = _mm256_hadd_ps(t0, t1);
            let u1 = _mm256_hadd_ps(t2, t3);
            let lo = _mm256_permute2f128_ps::<0x20>(u0, u1);
            let hi = _mm256_permute2f128_ps::<0x31>(u0, u1);
            _mm256_add_ps(lo, hi)
        }
    }

    /// The 4 horizontal sums of `v[0..4]`, in order.
    #[inline(always)]
    unsafe fn reduce4(v: [__m256; 4]) -> __m128 {
        // SAFETY: register-only intrinsics; AVX2 is present (module comment).
        unsafe {
            let u = _mm256_hadd_ps(_mm256_hadd_ps(v[0], v[1]), _mm256_hadd_ps(v[2], v[3]));
            _mm_add_ps(_mm256_castps256_ps128(u), _mm256_extractf128_ps::<1>(u))
        }
    }

    /// Sums of the first `R` rows of a group against one window; rows `R..8`
    /// come out zero.
    #[inline(always)]
    unsafe fn step_rows<const R: usize>(wg: &[Block<ROWS>], x: &[f32]) -> __m256 {
        // SAFETY: AVX2+FMA present (caller); loads only through `load`/`load_w`.
        unsafe {
            let mut acc = [_mm256_setzero_ps(); ROWS];
            for (xc, b) in x.chunks_exact(LANES).zip(wg) {
                let xv = load(lanes(xc));
                for (a, wr) in acc[..R].iter_mut().zip(b) {
                    *a = _mm256_fmadd_ps(load_w(wr), xv, *a);
                }
            }
            reduce8(acc)
        }
    }

    /// Sums of the first `R` (9 to 15) rows of the wide group against one
    /// window into `z[..16]`; rows `R..16` come out zero.
    #[inline(always)]
    unsafe fn step_wide<const R: usize>(wg: &[Block<WIDE>], x: &[f32], z: &mut [f32]) {
        // SAFETY: AVX2+FMA present (caller); loads only through `load`/`load_w`,
        // stores through `store`.
        unsafe {
            let mut acc = [_mm256_setzero_ps(); WIDE];
            for (xc, b) in x.chunks_exact(LANES).zip(wg) {
                let xv = load(lanes(xc));
                for (a, wr) in acc[..R].iter_mut().zip(b) {
                    *a = _mm256_fmadd_ps(load_w(wr), xv, *a);
                }
            }
            let [a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15] = acc;
            store(z, reduce8([a0, a1, a2, a3, a4, a5, a6, a7]));
            store(&mut z[LANES..], reduce8([a8, a9, a10, a11, a12, a13, a14, a15]));
        }
    }

    /// Hidden sums of every padded row (the padding rows come out zero).
    #[target_feature(enable = "avx2,fma")]
    unsafe fn step(w: &Weights, x: &[f32], z: &mut [f32]) {
        let chunks = w.stride / LANES;
        let x = &x[..w.stride];
        if !w.wide.is_empty() {
            // SAFETY: AVX2+FMA present.
            unsafe {
                match w.h {
                    15 => step_wide::<15>(&w.wide, x, z),
                    14 => step_wide::<14>(&w.wide, x, z),
                    13 => step_wide::<13>(&w.wide, x, z),
                    12 => step_wide::<12>(&w.wide, x, z),
                    11 => step_wide::<11>(&w.wide, x, z),
                    10 => step_wide::<10>(&w.wide, x, z),
                    _ => step_wide::<9>(&w.wide, x, z),
                }
            }
            return;
        }
        for (g, (wg, zg)) in w.step.chunks_exact(chunks).zip(z.chunks_exact_mut(ROWS)).enumerate() {
            // SAFETY: AVX2+FMA present.
            unsafe {
                let v = match w.live(g, ROWS) {
                    8 => step_rows::<8>(wg, x),
                    7 => step_rows::<7>(wg, x),
                    6 => step_rows::<6>(wg, x),
                    5 => step_rows::<5>(wg, x),
                    4 => step_rows::<4>(wg, x),
                    3 => step_rows::<3>(wg, x),
                    2 => step_rows::<2>(wg, x),
                    1 => step_rows::<1>(wg, x),
                    _ => _mm256_setzero_ps(),
                };
                store(zg, v);
            }
        }
    }

    /// The first `R` rows of a [`BATCH_ROWS`] group against [`BATCH_T`]
    /// windows; `z[j·hpad ..][..4]` receives window `j` (rows `R..4` zero).
    #[inline(always)]
    unsafe fn batch_rows<const R: usize>(
        wg: &[Block<BATCH_ROWS>],
        xs: [&[f32]; BATCH_T],
        hpad: usize,
        z: &mut [f32],
    ) {
        // SAFETY: AVX2+FMA present (caller); loads only through `load`/`load_w`,
        // stores through `store4`.
        unsafe {
            let mut acc = [[_mm256_setzero_ps(); BATCH_ROWS]; BATCH_T];
            for (((c0, c1), c2), b) in xs[0]
                .chunks_exact(LANES)
                .zip(xs[1].chunks_exact(LANES))
                .zip(xs[2].chunks_exact(LANES))
                .zip(wg)
            {
                let xv = [load(lanes(c0)), load(lanes(c1)), load(lanes(c2))];
                for (r, wr) in b[..R].iter().enumerate() {
                    let wv = load_w(wr);
                    for (j, x) in xv.iter().enumerate() {
                        acc[j][r] = _mm256_fmadd_ps(wv, *x, acc[j][r]);
                    }
                }
            }
            for (j, a) in acc.into_iter().enumerate() {
                store4(&mut z[j * hpad..], reduce4(a));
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
            let xs = [
                &p[t0 * cp..t0 * cp + stride],
                &p[(t0 + 1) * cp..(t0 + 1) * cp + stride],
                &p[(t0 + 2) * cp..(t0 + 2) * cp + stride],
            ];
            let zt = &mut z[t0 * hpad..(t0 + BATCH_T) * hpad];
            for (g, wg) in w.batch.chunks_exact(chunks).enumerate() {
                let zg = &mut zt[g * BATCH_ROWS..];
                // SAFETY: AVX2+FMA present.
                unsafe {
                    match w.live(g, BATCH_ROWS) {
                        4 => batch_rows::<4>(wg, xs, hpad, zg),
                        3 => batch_rows::<3>(wg, xs, hpad, zg),
                        2 => batch_rows::<2>(wg, xs, hpad, zg),
                        1 => batch_rows::<1>(wg, xs, hpad, zg),
                        _ => batch_rows::<0>(wg, xs, hpad, zg),
                    }
                }
            }
            t0 += BATCH_T;
        }
        for t in full..n {
            // SAFETY: as above.
            unsafe { step(w, &p[t * cp..t * cp + stride], &mut z[t * hpad..(t + 1) * hpad]) }
        }
    }

    /// `tanh` of 8 lanes: the rational function of [`super::tanh_f32`], its
    /// polynomials in `y = x²` evaluated by Estrin's scheme (dependency depth 4
    /// instead of Horner's 6 and 3: this sits on the latency path of every
    /// sample).
    #[inline(always)]
    unsafe fn tanh8(x: __m256) -> __m256 {
        // SAFETY: register-only intrinsics; AVX2+FMA present (caller).
        unsafe {
            let c = |v: f32| _mm256_set1_ps(v);
            let fma = |a, b, c| _mm256_fmadd_ps(a, b, c);
            // max/min return the second operand when one is NaN: NaN stays NaN
            let x = _mm256_min_ps(c(TANH_CLAMP), _mm256_max_ps(c(-TANH_CLAMP), x));
            let y = _mm256_mul_ps(x, x);
            let y2 = _mm256_mul_ps(y, y);
            let y4 = _mm256_mul_ps(y2, y2);
            let a = TANH_A;
            let e0 = fma(c(a[1]), y, c(a[0]));
            let e1 = fma(c(a[3]), y, c(a[2]));
            let e2 = fma(c(a[5]), y, c(a[4]));
            let f0 = fma(e1, y2, e0);
            let f1 = fma(c(a[6]), y2, e2);
            let p = fma(f1, y4, f0);
            let b = TANH_B;
            let g0 = fma(c(b[1]), y, c(b[0]));
            let g1 = fma(c(b[3]), y, c(b[2]));
            let q = fma(g1, y2, g0);
            _mm256_div_ps(_mm256_mul_ps(x, p), q)
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn hidden(f: super::super::Transfer, z: &mut [f32], b: &[f32]) {
        use super::super::Transfer;
        match f {
            Transfer::Tansig | Transfer::Logsig | Transfer::Purelin if b.len().is_multiple_of(LANES) => {
                for row in z.chunks_exact_mut(b.len()) {
                    for (zc, bc) in row.chunks_exact_mut(LANES).zip(b.chunks_exact(LANES)) {
                        // SAFETY: AVX2+FMA present; 8-float slices.
                        unsafe {
                            let v = _mm256_add_ps(load(lanes(zc)), load(lanes(bc)));
                            let v = match f {
                                Transfer::Tansig => tanh8(v),
                                Transfer::Logsig => {
                                    let h = _mm256_set1_ps(0.5);
                                    _mm256_fmadd_ps(h, tanh8(_mm256_mul_ps(h, v)), h)
                                }
                                _ => v,
                            };
                            store(zc, v);
                        }
                    }
                }
            }
            _ => super::hidden_generic(f, z, b),
        }
    }

    /// `n[r] = b[r] + Σ_i lw[r·hpad + i]·a[i]` in `f64`, 4 lanes at a time
    /// into two accumulators (`hpad` is a multiple of 8): half the FMA
    /// latency chain on the path every output waits on.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn output_sums(lw: &[f64], b: &[f64], a: &[f32], n: &mut [f64]) {
        let hpad = a.len();
        for (r, nr) in n.iter_mut().enumerate() {
            let row = &lw[r * hpad..(r + 1) * hpad];
            // SAFETY: AVX2+FMA present; 4-element loads from 4-element halves
            // of 8-element chunks.
            unsafe {
                let (mut a0, mut a1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
                for (ac, wc) in a.chunks_exact(8).zip(row.chunks_exact(8)) {
                    let (al, ah) = (&ac[..4], &ac[4..]);
                    let (wl, wh) = (&wc[..4], &wc[4..]);
                    a0 = _mm256_fmadd_pd(
                        _mm256_loadu_pd(wl.as_ptr()),
                        _mm256_cvtps_pd(_mm_loadu_ps(al.as_ptr())),
                        a0,
                    );
                    a1 = _mm256_fmadd_pd(
                        _mm256_loadu_pd(wh.as_ptr()),
                        _mm256_cvtps_pd(_mm_loadu_ps(ah.as_ptr())),
                        a1,
                    );
                }
                let acc = _mm256_add_pd(a0, a1);
                let s = _mm_add_pd(_mm256_castpd256_pd128(acc), _mm256_extractf128_pd::<1>(acc));
                let s = _mm_add_sd(s, _mm_unpackhi_pd(s, s));
                *nr = b[r] + _mm_cvtsd_f64(s);
            }
        }
    }

    /// [`output_sums`] for each `hpad`-row of `a` into the `Kp`-rows of `n`.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn output_sums_block(lw: &[f64], b: &[f64], a: &[f32], n: &mut [f64]) {
        let (kp, hpad) = (b.len(), lw.len() / b.len().max(1));
        for (at, nt) in a.chunks_exact(hpad).zip(n.chunks_exact_mut(kp)) {
            // SAFETY: AVX2+FMA present (this function's own requirement).
            unsafe { output_sums(lw, b, at, nt) }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn activate(f: super::super::Transfer, z: &mut [f64]) {
        super::activate_generic(f, z)
    }

    // Dispatch helpers: sound because `Kernel::Avx2Fma` is only constructed by
    // `Kernel::detect` after `is_x86_feature_detected!("avx2")` and `("fma")`.

    pub(super) fn step_checked(w: &Weights, x: &[f32], z: &mut [f32]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { step(w, x, z) }
    }

    pub(super) fn batch_checked(w: &Weights, p: &[f32], cp: usize, n: usize, z: &mut [f32]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { batch(w, p, cp, n, z) }
    }

    pub(super) fn hidden_checked(f: super::super::Transfer, z: &mut [f32], b: &[f32]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { hidden(f, z, b) }
    }

    pub(super) fn output_sums_checked(lw: &[f64], b: &[f64], a: &[f32], n: &mut [f64]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { output_sums(lw, b, a, n) }
    }

    #[target_feature(enable = "avx2,fma")]
    unsafe fn fft_round(f: &FftConv, p: &[f32], z: &mut [f32], s: &mut FftScratch) {
        f.round::<true>(p, z, s)
    }

    pub(super) fn fft_round_checked(f: &FftConv, p: &[f32], z: &mut [f32], s: &mut FftScratch) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { fft_round(f, p, z, s) }
    }

    pub(super) fn output_sums_block_checked(lw: &[f64], b: &[f64], a: &[f32], n: &mut [f64]) {
        // SAFETY: the CPU has AVX2 and FMA (see above).
        unsafe { output_sums_block(lw, b, a, n) }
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
        Kernel::Portable => step_generic(w, x, z),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::step_checked(w, x, z),
    }
}

/// Hidden sums of `n` windows `cp` floats apart (`p.len() ≥ (n−1)·cp + stride`,
/// `z.len() ≥ n·hpad`).
pub(crate) fn batch(kernel: Kernel, w: &Weights, p: &[f32], cp: usize, n: usize, z: &mut [f32]) {
    match kernel {
        Kernel::Portable => batch_generic(w, p, cp, n, z),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::batch_checked(w, p, cp, n, z),
    }
}

/// One round of the FFT batch path ([`FftConv::round`]), compiled for AVX2+FMA
/// where the CPU has them.
pub(crate) fn fft_round(kernel: Kernel, f: &FftConv, p: &[f32], z: &mut [f32], s: &mut FftScratch) {
    match kernel {
        Kernel::Portable => f.round::<false>(p, z, s),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::fft_round_checked(f, p, z, s),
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

/// Output-layer sums `n[r] = b[r] + lw[r]·a` in `f64`; `lw` is `n.len() × a.len()`
/// row-major (`a.len()` = `hpad`, a multiple of 8; padded columns zero).
#[inline]
pub(crate) fn output_sums(kernel: Kernel, lw: &[f64], b: &[f64], a: &[f32], n: &mut [f64]) {
    match kernel {
        Kernel::Portable => {
            let hpad = a.len();
            for (r, nr) in n.iter_mut().enumerate() {
                let row = &lw[r * hpad..(r + 1) * hpad];
                *nr = b[r] + row.iter().zip(a).map(|(w, x)| w * f64::from(*x)).sum::<f64>();
            }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::output_sums_checked(lw, b, a, n),
    }
}

/// [`output_sums`] of a block: `a` is `T × hpad`, `n` receives `T × Kp`
/// (`Kp = b.len()`); `hpad` must be a multiple of 8.
pub(crate) fn output_sums_block(kernel: Kernel, lw: &[f64], b: &[f64], a: &[f32], n: &mut [f64]) {
    match kernel {
        Kernel::Portable => {
            let (kp, hpad) = (b.len(), lw.len() / b.len().max(1));
            for (at, nt) in a.chunks_exact(hpad).zip(n.chunks_exact_mut(kp)) {
                output_sums(kernel, lw, b, at, nt);
            }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2Fma => avx2::output_sums_block_checked(lw, b, a, n),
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

/// `tanh_f32` clamps here (beyond it the rational function is 1 to `f32` precision).
const TANH_CLAMP: f32 = 7.905_311;
/// Odd numerator coefficients of `tanh_f32`: `x·(A1 + A3·x² + … + A13·x¹²)`.
const TANH_A: [f32; 7] = [
    4.893_524_5e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_672e-11,
    2.000_188e-13,
    -2.760_768_5e-16,
];
/// Even denominator coefficients: `B0 + B2·x² + B4·x⁴ + B6·x⁶`.
const TANH_B: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347e-4, 1.198_258_4e-6];

/// `tanh` in `f32` as a rational function (the minimax approximation Eigen and
/// TensorFlow use: odd degree-13 numerator, even degree-6 denominator, clamped at
/// ±7.9053), absolute error below 1e-6; vectorises (no libm call, one division).
/// NaN in → NaN out.
#[inline(always)]
pub(crate) fn tanh_f32(x: f32) -> f32 {
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let mut p = TANH_A[6];
    for a in TANH_A[..6].iter().rev() {
        p = p * x2 + a;
    }
    let mut q = TANH_B[3];
    for b in TANH_B[..3].iter().rev() {
        q = q * x2 + b;
    }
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
    use super::super::Transfer;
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
    fn vector_hidden_layer_matches_libm_and_keeps_nan() {
        // the AVX2 tanh/logsig (when this CPU has it) and the portable ones
        let b = [0.25f32; 16];
        for k in [Kernel::Portable, Kernel::detect()] {
            for f in [Transfer::Tansig, Transfer::Logsig, Transfer::Purelin] {
                let mut worst: f64 = 0.0;
                for i in -5000..5000 {
                    let mut z: Vec<f32> = (0..16).map(|l| (i * 16 + l) as f32 * 1.3e-4).collect();
                    let x: Vec<f64> = z.iter().map(|v| f64::from(*v) + 0.25).collect();
                    hidden(k, f, &mut z, &b);
                    for (g, x) in z.iter().zip(&x) {
                        let want = match f {
                            Transfer::Tansig => x.tanh(),
                            Transfer::Logsig => 1.0 / (1.0 + (-x).exp()),
                            _ => *x,
                        };
                        worst = worst.max((f64::from(*g) - want).abs());
                    }
                }
                assert!(worst < 1.5e-6, "{k:?} {f:?}: {worst}");
            }
            let mut z = [f32::NAN, 50.0, -50.0, 0.0, 1.0, -1.0, 3.0, 1e30];
            hidden(k, Transfer::Tansig, &mut z, &[0.0; 8]);
            assert!(z[0].is_nan(), "{k:?}");
            // saturated: 1 to within an f32 ulp (FMA rounds the rational differently)
            for (v, want) in [(z[1], 1.0), (z[2], -1.0), (z[3], 0.0), (z[7], 1.0)] {
                assert!((v - want).abs() <= 1.2e-7, "{k:?}: {v} vs {want}");
            }
        }
    }

    #[test]
    fn output_sums_agree() {
        let a: Vec<f32> = (0..16).map(|i| (i as f32 - 7.5) / 8.0).collect();
        let lw: Vec<f64> = (0..3 * 16).map(|i| ((i * 29 % 31) as f64 - 15.0) / 15.0).collect();
        let b = [0.5, -0.25, 2.0];
        for k in [Kernel::Portable, Kernel::detect()] {
            let mut n = [0.0; 3];
            output_sums(k, &lw, &b, &a, &mut n);
            for r in 0..3 {
                let want: f64 = b[r] + (0..16).map(|i| lw[r * 16 + i] * f64::from(a[i])).sum::<f64>();
                assert!((n[r] - want).abs() < 1e-12, "{k:?} row {r}");
            }
            // the block form: the same rows for each of two samples
            let a2: Vec<f32> = a.iter().chain(a.iter().rev()).copied().collect();
            let mut nb = [0.0; 6];
            output_sums_block(k, &lw, &b, &a2, &mut nb);
            for t in 0..2 {
                let mut want = [0.0; 3];
                output_sums(Kernel::Portable, &lw, &b, &a2[t * 16..(t + 1) * 16], &mut want);
                for r in 0..3 {
                    assert!((nb[t * 3 + r] - want[r]).abs() < 1e-12, "{k:?} block t={t} row {r}");
                }
            }
        }
    }

    #[test]
    fn kernels_agree_for_every_row_count() {
        // h from 1 to 16 exercises every partial row group of both layouts
        let stride = 3 * LANES;
        for h in 1usize..=16 {
            let hpad = h.div_ceil(ROWS) * ROWS;
            let mut w: Vec<f32> = (0..hpad * stride).map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0).collect();
            w[h * stride..].iter_mut().for_each(|v| *v = 0.0);
            let p: Vec<f32> = (0..(9 * 2 + stride)).map(|i| ((i * 13 % 17) as f32 - 8.0) / 8.0).collect();
            let n = 10; // 3 full batch groups and a tail
            let wts = Weights::new(&w, h, hpad, stride);
            for k in [Kernel::Portable, Kernel::detect()] {
                let mut zb = vec![f32::NAN; n * hpad];
                let mut zs = vec![f32::NAN; hpad];
                batch(k, &wts, &p, 2, n, &mut zb);
                for t in 0..n {
                    step(k, &wts, &p[t * 2..], &mut zs);
                    for r in 0..hpad {
                        let exact: f64 =
                            (0..stride).map(|i| w[r * stride + i] as f64 * p[t * 2 + i] as f64).sum();
                        assert!((zs[r] as f64 - exact).abs() < 1e-5, "{k:?} h={h} step t={t} r={r}");
                        assert!(
                            (zb[t * hpad + r] as f64 - exact).abs() < 1e-5,
                            "{k:?} h={h} batch t={t} r={r}"
                        );
                    }
                }
            }
        }
    }
}
