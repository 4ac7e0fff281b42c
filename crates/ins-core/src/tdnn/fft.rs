//! The batch input layer by FFT overlap-save block convolution.
//!
//! The input layer is `Cp × H` FIR filters of `taps` taps over the frame
//! stream: `z_r(t) = Σ_ch Σ_d w[r, d, ch]·u_ch(t−d)`. Over a block of `L`
//! outputs, overlap-save computes it as a cyclic convolution of size
//! `n = L + taps − 1`: the FFT of each channel's `n`-sample segment, one complex
//! multiply-add per (bin, channel, hidden row) with the filters' spectra
//! (computed once, in `f64`, at load time), and one inverse FFT per hidden row;
//! the first `taps − 1` outputs of each block wrap around and are dropped.
//! For the thesis shape (41 taps, 6 channels, 15 hidden, `n` = 256, `L` = 216)
//! that is about 85 vector operations per sample instead of 465 FMAs.
//!
//! Two choices make it cheap and short:
//!
//! - **SIMD across signals.** A vector holds one value of [`LANES`] signals
//!   (channels going in, hidden rows coming out), so each FFT is plain scalar
//!   radix-2 code on 8-lane vectors, without shuffles or transposes: the frame
//!   stream (`[t][ch]`) and the hidden sums (`[t][row]`) already have this
//!   layout. One forward FFT covers up to 8 channels, one inverse FFT 8 hidden
//!   rows.
//! - **Two blocks per complex FFT.** The filters are real, so a complex input
//!   `a + i·b` (segment `a` as the real part, the next block's segment `b` as the
//!   imaginary part) convolves to `(h∗a) + i·(h∗b)`: one complex FFT of size `n`
//!   serves two blocks (a round of `2L` samples), with no real-FFT
//!   post-processing.
//!
//! The forward FFT is decimation in frequency (natural order in, bit-reversed
//! out), the inverse decimation in time (bit-reversed in, natural out); the
//! filter spectra are stored bit-reversed too, so no permutation is ever done.
//!
//! Accuracy: `f32` FFT rounding grows with the energy of the whole segment,
//! not just of one window, so a round whose preprocessed inputs exceed
//! [`INPUT_LIMIT`] in magnitude (or hold a NaN or infinity) runs the direct
//! kernel instead: an outlier spoils no other output than the direct path
//! would, and a non-finite input makes NaN exactly the outputs whose window
//! holds it. Inputs within the limit (`mapminmax` maps the training range to
//! −1…1) stay within 1e-5 of the `f64` reference (`tdnn/tests.rs`).

use super::kernel::{Chunk, LANES};

/// Preprocessed input magnitude above which a round runs the direct kernel.
pub(crate) const INPUT_LIMIT: f32 = 8.0;

/// Per-stage twiddles and filter spectra of one model.
#[derive(Debug, Clone)]
pub(crate) struct FftConv {
    /// FFT size (power of two).
    pub(crate) n: usize,
    /// Valid outputs per block: `n − taps + 1`.
    pub(crate) valid: usize,
    /// Window length in frames.
    taps: usize,
    /// Kept channels and their vector groups (`⌈cp/8⌉`).
    cp: usize,
    ci: usize,
    /// Hidden-row vector groups (`hpad/8`).
    hv: usize,
    /// Twiddles `e^(−2πij/(2m))`, `j < m`, of the stage with half-size `m`, at
    /// offset `m − 1` (stages `m = 1, 2, 4, …, n/2`: `n − 1` entries).
    tw_re: Vec<f32>,
    tw_im: Vec<f32>,
    /// Filter spectra `/n`, bit-reversed bin order: for each bin, each channel,
    /// each hidden group, the real then the imaginary chunk (rows in lanes).
    spec: Vec<Chunk>,
}

/// Scratch of one round: the channel spectra and the hidden-row spectra.
#[derive(Debug, Clone)]
pub(crate) struct FftScratch {
    xre: Vec<Chunk>,
    xim: Vec<Chunk>,
    zre: Vec<Chunk>,
    zim: Vec<Chunk>,
}

/// Forward DIF FFT in `f64` (natural order in, bit-reversed out), the same
/// butterflies as [`FftConv::dif`]: for the filter spectra.
fn dif_f64(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut m = n / 2;
    while m >= 1 {
        for s in (0..n).step_by(2 * m) {
            for j in 0..m {
                let (wi, wr) = (-std::f64::consts::PI * j as f64 / m as f64).sin_cos();
                let (ar, ai, br, bi) = (re[s + j], im[s + j], re[s + j + m], im[s + j + m]);
                re[s + j] = ar + br;
                im[s + j] = ai + bi;
                let (dr, di) = (ar - br, ai - bi);
                re[s + j + m] = dr * wr - di * wi;
                im[s + j + m] = dr * wi + di * wr;
            }
        }
        m /= 2;
    }
}

type V = [f32; LANES];

#[inline(always)]
fn add(a: &V, b: &V) -> V {
    std::array::from_fn(|l| a[l] + b[l])
}

#[inline(always)]
fn sub(a: &V, b: &V) -> V {
    std::array::from_fn(|l| a[l] - b[l])
}

/// `a·b + c`, fused when the variant has FMA.
#[inline(always)]
fn fma<const FMA: bool>(a: &V, b: f32, c: &V) -> V {
    if FMA {
        std::array::from_fn(|l| a[l].mul_add(b, c[l]))
    } else {
        std::array::from_fn(|l| a[l] * b + c[l])
    }
}

/// `c − a·b`, fused when the variant has FMA.
#[inline(always)]
fn fnma<const FMA: bool>(a: &V, b: f32, c: &V) -> V {
    if FMA {
        std::array::from_fn(|l| (-a[l]).mul_add(b, c[l]))
    } else {
        std::array::from_fn(|l| c[l] - a[l] * b)
    }
}

#[inline(always)]
fn scale(a: &V, b: f32) -> V {
    std::array::from_fn(|l| a[l] * b)
}

impl FftConv {
    /// Spectra of `dense` (`h × taps × cp`, per delay `d`, `f64`) for blocks of
    /// at least `2·(taps − 1)` outputs (FFT size at least 64).
    pub(crate) fn new(dense: &[f64], (h, hpad, taps, cp): (usize, usize, usize, usize)) -> FftConv {
        let n = (4 * taps.saturating_sub(1)).max(64).next_power_of_two();
        let (ci, hv) = (cp.div_ceil(LANES), hpad / LANES);
        let (mut tw_re, mut tw_im) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut m = 1;
        while m < n {
            for j in 0..m {
                let (s, c) = (-std::f64::consts::PI * j as f64 / m as f64).sin_cos();
                tw_re.push(c as f32);
                tw_im.push(s as f32);
            }
            m *= 2;
        }
        let mut spec = vec![Chunk::default(); n * cp * hv * 2];
        let (mut re, mut im) = (vec![0f64; n], vec![0f64; n]);
        for r in 0..h {
            for ch in 0..cp {
                re.iter_mut().for_each(|v| *v = 0.0);
                im.iter_mut().for_each(|v| *v = 0.0);
                for d in 0..taps {
                    re[d] = dense[(r * taps + d) * cp + ch] / n as f64;
                }
                dif_f64(&mut re, &mut im);
                let (g, l) = (r / LANES, r % LANES);
                for f in 0..n {
                    let o = ((f * cp + ch) * hv + g) * 2;
                    spec[o].0[l] = re[f] as f32;
                    spec[o + 1].0[l] = im[f] as f32;
                }
            }
        }
        FftConv { n, valid: n + 1 - taps, taps, cp, ci, hv, tw_re, tw_im, spec }
    }

    /// Fresh scratch for [`FftConv::round`].
    pub(crate) fn scratch(&self) -> FftScratch {
        FftScratch {
            xre: vec![Chunk::default(); self.ci * self.n],
            xim: vec![Chunk::default(); self.ci * self.n],
            zre: vec![Chunk::default(); self.hv * self.n],
            zim: vec![Chunk::default(); self.hv * self.n],
        }
    }

    /// Samples per round: two blocks.
    pub(crate) fn round_len(&self) -> usize {
        2 * self.valid
    }

    /// Hidden sums of one round: `p` holds `taps − 1` history frames and then
    /// the round's `2L` frames (`cp` floats each; frames past the stream's end
    /// finite, e.g. zero); `z` (`2L × hpad`) receives the sums of those `2L`
    /// samples.
    #[inline(always)]
    pub(crate) fn round<const FMA: bool>(&self, p: &[f32], z: &mut [f32], s: &mut FftScratch) {
        let (n, cp, valid, hist) = (self.n, self.cp, self.valid, self.taps - 1);
        let hpad = self.hv * LANES;
        // segment a: frames 0..n, segment b: frames L..L+n
        for gi in 0..self.ci {
            let lanes = (cp - gi * LANES).min(LANES);
            let (xr, xi) = (&mut s.xre[gi * n..(gi + 1) * n], &mut s.xim[gi * n..(gi + 1) * n]);
            for (i, (r, im)) in xr.iter_mut().zip(xi.iter_mut()).enumerate() {
                let (a, b) = ((i * cp + gi * LANES), ((i + valid) * cp + gi * LANES));
                r.0[..lanes].copy_from_slice(&p[a..a + lanes]);
                im.0[..lanes].copy_from_slice(&p[b..b + lanes]);
            }
            Self::dif::<FMA>(xr, xi, &self.tw_re, &self.tw_im);
        }
        self.multiply::<FMA>(s);
        for g in 0..self.hv {
            let (zr, zi) = (&mut s.zre[g * n..(g + 1) * n], &mut s.zim[g * n..(g + 1) * n]);
            Self::dit::<FMA>(zr, zi, &self.tw_re, &self.tw_im);
            for (t, (r, im)) in zr[hist..].iter().zip(&zi[hist..]).enumerate() {
                let (a, b) = (t * hpad + g * LANES, (t + valid) * hpad + g * LANES);
                z[a..a + LANES].copy_from_slice(&r.0);
                z[b..b + LANES].copy_from_slice(&im.0);
            }
        }
    }

    /// `Z[f][row] = Σ_ch H[f][ch][row]·X[f][ch]` (complex) for every bin.
    /// Four accumulators per hidden group (the real and imaginary products
    /// apart) keep four independent FMA chains.
    #[inline(always)]
    fn multiply<const FMA: bool>(&self, s: &mut FftScratch) {
        let (n, cp, hv) = (self.n, self.cp, self.hv);
        let mut x = [(0f32, 0f32); 64];
        let x = &mut x[..cp.min(64)];
        for (f, w) in self.spec.chunks_exact(cp * hv * 2).enumerate() {
            if cp > 64 {
                self.multiply_wide::<FMA>(f, w, s);
                continue;
            }
            for (ch, v) in x.iter_mut().enumerate() {
                let o = ch / LANES * n + f;
                *v = (s.xre[o].0[ch % LANES], s.xim[o].0[ch % LANES]);
            }
            for g in 0..hv {
                let (mut rr, mut ii, mut ri, mut ir) =
                    ([0f32; LANES], [0f32; LANES], [0f32; LANES], [0f32; LANES]);
                for (&(xr, xi), wc) in x.iter().zip(w[2 * g..].chunks(2 * hv)) {
                    let (wr, wi) = (&wc[0].0, &wc[1].0);
                    rr = fma::<FMA>(wr, xr, &rr);
                    ii = fma::<FMA>(wi, xi, &ii);
                    ri = fma::<FMA>(wr, xi, &ri);
                    ir = fma::<FMA>(wi, xr, &ir);
                }
                s.zre[g * n + f].0 = sub(&rr, &ii);
                s.zim[g * n + f].0 = add(&ri, &ir);
            }
        }
    }

    /// [`FftConv::multiply`] of one bin for more than 64 channels.
    #[inline(never)]
    fn multiply_wide<const FMA: bool>(&self, f: usize, w: &[Chunk], s: &mut FftScratch) {
        let (n, cp, hv) = (self.n, self.cp, self.hv);
        for g in 0..hv {
            let (mut ar, mut ai) = ([0f32; LANES], [0f32; LANES]);
            for ch in 0..cp {
                let o = ch / LANES * n + f;
                let (xr, xi) = (s.xre[o].0[ch % LANES], s.xim[o].0[ch % LANES]);
                let (wr, wi) = (&w[(ch * hv + g) * 2].0, &w[(ch * hv + g) * 2 + 1].0);
                ar = fma::<FMA>(wr, xr, &ar);
                ar = fnma::<FMA>(wi, xi, &ar);
                ai = fma::<FMA>(wr, xi, &ai);
                ai = fma::<FMA>(wi, xr, &ai);
            }
            s.zre[g * n + f].0 = ar;
            s.zim[g * n + f].0 = ai;
        }
    }

    /// In-place forward FFT (decimation in frequency), bit-reversed output.
    /// Two radix-2 stages per pass over the data (radix 2², half the loads
    /// and stores of one stage per pass); a single stage when the count is odd.
    #[inline(always)]
    fn dif<const FMA: bool>(re: &mut [Chunk], im: &mut [Chunk], tw_re: &[f32], tw_im: &[f32]) {
        let n = re.len();
        let tw = |m: usize| (&tw_re[m - 1..2 * m - 1], &tw_im[m - 1..2 * m - 1]);
        let mut m = n / 2;
        while m >= 2 {
            // stages `m` (pairs j, j+2q) and `q = m/2` (pairs j, j+q)
            let q = m / 2;
            let ((w1r, w1i), (w3r, w3i)) = (tw(m), tw(q));
            for (r, i) in re.chunks_exact_mut(4 * q).zip(im.chunks_exact_mut(4 * q)) {
                let (r01, r23) = r.split_at_mut(2 * q);
                let ((r0, r1), (r2, r3)) = (r01.split_at_mut(q), r23.split_at_mut(q));
                let (i01, i23) = i.split_at_mut(2 * q);
                let ((i0, i1), (i2, i3)) = (i01.split_at_mut(q), i23.split_at_mut(q));
                for j in 0..q {
                    let x0 = (r0[j].0, i0[j].0);
                    let x1 = (r1[j].0, i1[j].0);
                    let x2 = (r2[j].0, i2[j].0);
                    let x3 = (r3[j].0, i3[j].0);
                    let y0 = cadd(&x0, &x2);
                    let y2 = cmul::<FMA>(&csub(&x0, &x2), w1r[j], w1i[j]);
                    let y1 = cadd(&x1, &x3);
                    let y3 = cmul::<FMA>(&csub(&x1, &x3), w1r[j + q], w1i[j + q]);
                    let z0 = cadd(&y0, &y1);
                    let z1 = cmul::<FMA>(&csub(&y0, &y1), w3r[j], w3i[j]);
                    let z2 = cadd(&y2, &y3);
                    let z3 = cmul::<FMA>(&csub(&y2, &y3), w3r[j], w3i[j]);
                    (r0[j].0, i0[j].0) = z0;
                    (r1[j].0, i1[j].0) = z1;
                    (r2[j].0, i2[j].0) = z2;
                    (r3[j].0, i3[j].0) = z3;
                }
            }
            m /= 4;
        }
        if m == 1 {
            for (r, i) in re.chunks_exact_mut(2).zip(im.chunks_exact_mut(2)) {
                let (a, b) = ((r[0].0, i[0].0), (r[1].0, i[1].0));
                (r[0].0, i[0].0) = cadd(&a, &b);
                (r[1].0, i[1].0) = csub(&a, &b);
            }
        }
    }

    /// In-place inverse FFT (decimation in time, conjugate twiddles, no `1/n`),
    /// bit-reversed input; two stages per pass as in [`FftConv::dif`].
    #[inline(always)]
    fn dit<const FMA: bool>(re: &mut [Chunk], im: &mut [Chunk], tw_re: &[f32], tw_im: &[f32]) {
        let n = re.len();
        let tw = |m: usize| (&tw_re[m - 1..2 * m - 1], &tw_im[m - 1..2 * m - 1]);
        let mut m = 1;
        if n.trailing_zeros() % 2 == 1 {
            for (r, i) in re.chunks_exact_mut(2).zip(im.chunks_exact_mut(2)) {
                let (a, b) = ((r[0].0, i[0].0), (r[1].0, i[1].0));
                (r[0].0, i[0].0) = cadd(&a, &b);
                (r[1].0, i[1].0) = csub(&a, &b);
            }
            m = 2;
        }
        while m < n {
            // stages `m` (pairs j, j+m) and `2m` (pairs j, j+2m)
            let ((v1r, v1i), (v2r, v2i)) = (tw(m), tw(2 * m));
            for (r, i) in re.chunks_exact_mut(4 * m).zip(im.chunks_exact_mut(4 * m)) {
                let (r01, r23) = r.split_at_mut(2 * m);
                let ((r0, r1), (r2, r3)) = (r01.split_at_mut(m), r23.split_at_mut(m));
                let (i01, i23) = i.split_at_mut(2 * m);
                let ((i0, i1), (i2, i3)) = (i01.split_at_mut(m), i23.split_at_mut(m));
                for j in 0..m {
                    let x0 = (r0[j].0, i0[j].0);
                    let x1 = (r1[j].0, i1[j].0);
                    let x2 = (r2[j].0, i2[j].0);
                    let x3 = (r3[j].0, i3[j].0);
                    let t = cmulc::<FMA>(&x1, v1r[j], v1i[j]);
                    let (y0, y1) = (cadd(&x0, &t), csub(&x0, &t));
                    let t = cmulc::<FMA>(&x3, v1r[j], v1i[j]);
                    let (y2, y3) = (cadd(&x2, &t), csub(&x2, &t));
                    let t = cmulc::<FMA>(&y2, v2r[j], v2i[j]);
                    (r0[j].0, i0[j].0) = cadd(&y0, &t);
                    (r2[j].0, i2[j].0) = csub(&y0, &t);
                    let t = cmulc::<FMA>(&y3, v2r[j + m], v2i[j + m]);
                    (r1[j].0, i1[j].0) = cadd(&y1, &t);
                    (r3[j].0, i3[j].0) = csub(&y1, &t);
                }
            }
            m *= 4;
        }
    }
}

/// A complex vector: real and imaginary lanes.
type C = (V, V);

#[inline(always)]
fn cadd(a: &C, b: &C) -> C {
    (add(&a.0, &b.0), add(&a.1, &b.1))
}

#[inline(always)]
fn csub(a: &C, b: &C) -> C {
    (sub(&a.0, &b.0), sub(&a.1, &b.1))
}

/// `a·(c + i·s)`.
#[inline(always)]
fn cmul<const FMA: bool>(a: &C, c: f32, s: f32) -> C {
    (fnma::<FMA>(&a.1, s, &scale(&a.0, c)), fma::<FMA>(&a.0, s, &scale(&a.1, c)))
}

/// `a·(c − i·s)`.
#[inline(always)]
fn cmulc<const FMA: bool>(a: &C, c: f32, s: f32) -> C {
    (fma::<FMA>(&a.1, s, &scale(&a.0, c)), fnma::<FMA>(&a.0, s, &scale(&a.1, c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_equals_direct_convolution() {
        // 3 channels, 5 hidden rows (hpad 8), 9 taps: n = 64 (even stage count);
        // 10 channels (two input groups), 33 taps: n = 128 (odd)
        for (h, hpad, taps, cp, n) in [(5, 8, 9, 3, 64), (11, 16, 33, 10, 128)] {
            check_round(h, hpad, taps, cp, n);
        }
    }

    fn check_round(h: usize, hpad: usize, taps: usize, cp: usize, n: usize) {
        let dense: Vec<f64> = (0..h * taps * cp).map(|i| ((i * 37 % 101) as f64 - 50.0) / 50.0).collect();
        let c = FftConv::new(&dense, (h, hpad, taps, cp));
        assert_eq!((c.n, c.valid), (n, n + 1 - taps));
        let frames = taps - 1 + c.round_len();
        let p: Vec<f32> = (0..frames * cp).map(|i| ((i * 13 % 29) as f32 - 14.0) / 14.0).collect();
        let mut s = c.scratch();
        for fma in [false, true] {
            let mut z = vec![f32::NAN; c.round_len() * hpad];
            if fma {
                c.round::<true>(&p, &mut z, &mut s);
            } else {
                c.round::<false>(&p, &mut z, &mut s);
            }
            for t in 0..c.round_len() {
                for r in 0..hpad {
                    let want: f64 = if r < h {
                        (0..taps)
                            .flat_map(|d| (0..cp).map(move |ch| (d, ch)))
                            .map(|(d, ch)| {
                                dense[(r * taps + d) * cp + ch] * p[(t + taps - 1 - d) * cp + ch] as f64
                            })
                            .sum()
                    } else {
                        0.0
                    };
                    let got = z[t * hpad + r] as f64;
                    assert!((got - want).abs() < 2e-5, "fma={fma} t={t} r={r}: {got} vs {want}");
                }
            }
        }
    }
}
