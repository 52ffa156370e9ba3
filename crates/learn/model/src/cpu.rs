//! The CNN-LSTM's inference path on the CPU, outside Burn.
//!
//! Burn's `flex` backend runs the encoder's small convolutions and the LSTM's 20
//! steps op by op; at batch 1 that is dominated by per-op overhead, by im2col and by
//! copying weights out of the module. [`CpuCnnLstm`] holds a host copy of a trained
//! [`CnnLstm`]'s weights, packed once when the predictor is built, and runs the same
//! network with explicit SIMD ([`pulp`]: AVX2/FMA picked at run time on x86-64, NEON
//! on aarch64, scalar elsewhere):
//!
//! - **first convolution**: the grids are binary, so its kernel is scattered from the
//!   occupied cells (a 100 × 100 grid has a few hundred) into a channels-last buffer;
//! - **second and third**: direct stride-2 convolutions, channels-last, with the
//!   output channels in SIMD registers and a few output positions per block (one
//!   fused multiply-add per weight and output, no im2col, no packing per call);
//! - **average pooling** of the third convolution's output, global or over
//!   `map_pool`² regions (`kernels::pool_into`, the training encoder's too);
//! - **LSTM**: the four gates' input projection for all steps, then one fused
//!   recurrent projection per step, on host vectors; the linear head;
//! - frames, and windows of a batch, in parallel with rayon.
//!
//! Equal to Burn's forward up to float rounding (the tests check 1e-5 against
//! [`CnnLstm::forward`]). Training keeps Burn (autodiff).

use burn::nn::Linear;
use pulp::{Simd, WithSimd};
use rayon::prelude::*;

use crate::cnn_lstm::CnnLstm;
use crate::error::ModelError;
use crate::kernels::{Isa, LANE_PAD, PackedConv, add_into, conv_layer_at, conv_side, pack_conv, pool_into};

/// A linear layer packed `w[i][o]` with `o` padded to [`LANE_PAD`].
#[derive(Debug, Clone)]
struct DenseLayer {
    d_in: usize,
    d_out: usize,
    d_out_pad: usize,
    w: Vec<f32>,
    b: Vec<f32>,
}

/// A host copy of a [`CnnLstm`] for inference on the CPU (see the module docs).
#[derive(Debug, Clone)]
pub struct CpuCnnLstm {
    cells: usize,
    conv: [PackedConv; 3],
    /// The first convolution's bias repeated for a row of outputs (added row by row).
    bias_row: Vec<f32>,
    /// Output side of each convolution.
    sides: [usize; 3],
    /// The second and third convolutions' output where their whole window lies on
    /// the empty grid's value (no occupied cell near, no padding): such outputs are
    /// this constant, and are written, not computed (most of a scan's grid is empty).
    background: [Vec<f32>; 2],
    gates_x: DenseLayer,
    gates_h: DenseLayer,
    head: DenseLayer,
    hidden: usize,
    /// The last step's values the head reads beside the state ([`CnnLstm::head_skip`]).
    head_skip: usize,
    horizon: usize,
    per_step: usize,
    /// Without it every grid is encoded as the empty one (the no-map ablation).
    map_input: bool,
    /// Regions a side the third convolution's output is pooled over.
    map_pool: usize,
    isa: Isa,
}

pub(crate) fn host(t: burn::tensor::Tensor<1>) -> Option<Vec<f32>> {
    t.into_data().try_to_vec::<f32>().ok()
}

fn pack_dense(linear: &Linear) -> Option<DenseLayer> {
    let [d_in, d_out] = linear.weight.val().dims();
    let raw = host(linear.weight.val().reshape([d_in * d_out]))?;
    let d_out_pad = d_out.div_ceil(LANE_PAD) * LANE_PAD;
    let mut w = vec![0.0f32; d_in * d_out_pad];
    for i in 0..d_in {
        w[i * d_out_pad..i * d_out_pad + d_out].copy_from_slice(&raw[i * d_out..(i + 1) * d_out]);
    }
    let mut b = vec![0.0f32; d_out_pad];
    if let Some(bias) = &linear.bias {
        b[..d_out].copy_from_slice(&host(bias.val()).filter(|b| b.len() == d_out)?);
    }
    Some(DenseLayer { d_in, d_out, d_out_pad, w, b })
}

thread_local! {
    /// Each thread's encoder buffers, kept between calls (a serving tick encodes one
    /// frame; allocating and zeroing 150 kB for it would cost a third of its time).
    static SCRATCH: std::cell::RefCell<Option<([usize; 8], Scratch)>> = const { std::cell::RefCell::new(None) };
}

/// Per-thread buffers of the encoder: the first and second convolutions' outputs,
/// channels-last, with the next layer's zero padding around them (never written).
struct Scratch {
    /// The first convolution's sums, `s1 × s1 × c1` (all zero between frames).
    acc: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
    c: Vec<f32>,
    /// The first and second convolutions' outputs that are not the background
    /// (all false between frames).
    touched: [Vec<bool>; 2],
    /// The output positions a convolution computes.
    list: Vec<usize>,
    /// [`needed`]'s per-row column flags.
    cols: Vec<bool>,
}

/// `ReLU(b + Σ w · x)` of a convolution whose every input cell holds `x` (per channel).
fn constant_output(layer: &PackedConv, x: &[f32]) -> Vec<f32> {
    let mut out = layer.b.clone();
    for tap in 0..layer.k * layer.k {
        for (ci, &xv) in x.iter().enumerate().take(layer.cin) {
            for (co, o) in out.iter_mut().enumerate() {
                *o += layer.w[(tap * layer.cin + ci) * layer.cout_pad + co] * xv;
            }
        }
    }
    out.iter_mut().for_each(|v| *v = v.max(0.0));
    out
}

/// The output positions of a `side × side` stride-2 convolution with kernel `k`
/// (padding `k / 2`) over an input of `side_in` cells whose window holds a touched
/// input cell or reaches the padding, into `list` (marked in `touched_out`); the
/// others are the background.
fn needed(
    (list, cols): (&mut Vec<usize>, &mut Vec<bool>),
    touched_in: &[bool],
    side_in: usize,
    side: usize,
    k: usize,
    touched_out: Option<&mut [bool]>,
) {
    list.clear();
    let p = k / 2;
    let mut out = touched_out;
    // Per input row, whether output column ox's k columns hold a touched cell (or reach
    // the padding, which counts as touched).
    cols.clear();
    cols.resize(side_in * side, false);
    for y in 0..side_in {
        let row = &touched_in[y * side_in..(y + 1) * side_in];
        for ox in 0..side {
            let x0 = 2 * ox;
            cols[y * side + ox] = x0 < p || x0 - p + k > side_in || row[x0 - p..x0 - p + k].contains(&true);
        }
    }
    for oy in 0..side {
        let y0 = 2 * oy;
        let border = y0 < p || y0 - p + k > side_in;
        for ox in 0..side {
            let need = border || (y0 - p..y0 - p + k).any(|y| cols[y * side + ox]);
            if need {
                list.push(oy * side + ox);
            }
            if let Some(t) = out.as_deref_mut() {
                t[oy * side + ox] = need;
            }
        }
    }
}

impl CpuCnnLstm {
    /// Packs `model` for grids of `cells × cells`; `None` when a layer is not one
    /// this path computes (then the caller keeps Burn's forward).
    pub fn from_model(model: &CnnLstm, cells: usize) -> Option<Self> {
        let c1 = pack_conv(&model.conv1, 1, 1, false)?;
        let c2 = pack_conv(&model.conv2, c1.cout, c1.cout_pad, true)?;
        let c3 = pack_conv(&model.conv3, c2.cout, c2.cout_pad, true)?;
        let s1 = conv_side(cells, c1.k)?;
        let s2 = conv_side(s1, c2.k)?;
        let s3 = conv_side(s2, c3.k)?;
        let bias_row = c1.b.repeat(s1);
        let empty1: Vec<f32> = c1.b.iter().map(|b| b.max(0.0)).collect();
        let bg2 = constant_output(&c2, &empty1);
        let bg3 = constant_output(&c3, &bg2);
        let gates_x = pack_dense(&model.gates_x)?;
        let gates_h = pack_dense(&model.gates_h)?;
        let mut head = pack_dense(&model.head)?;
        // The covariance outputs' gain, folded into their weights and biases once.
        for (o, g) in model.head_gains().into_iter().enumerate().filter(|(_, g)| *g != 1.0) {
            if o >= head.d_out {
                return None;
            }
            head.b[o] *= g;
            for i in 0..head.d_in {
                head.w[i * head.d_out_pad + o] *= g;
            }
        }
        let hidden = model.hidden;
        if cells == 0
            || !(1..=s3).contains(&model.map_pool)
            || gates_x.d_in < c3.cout * model.map_pool * model.map_pool + crate::SCALARS
            || hidden == 0
            || gates_x.d_out != 4 * hidden
            || gates_h.d_in != hidden
            || gates_h.d_out != 4 * hidden
            || head.d_in != hidden + model.head_skip
            || model.head_skip > gates_x.d_in - c3.cout * model.map_pool * model.map_pool
            || head.d_out != model.horizon * model.per_step
            || head.d_out == 0
        {
            return None;
        }
        Some(Self {
            cells,
            conv: [c1, c2, c3],
            bias_row,
            sides: [s1, s2, s3],
            background: [bg2, bg3],
            gates_x,
            gates_h,
            head,
            hidden,
            head_skip: model.head_skip,
            horizon: model.horizon,
            per_step: model.per_step,
            map_input: model.map_input,
            map_pool: model.map_pool,
            isa: Isa::Best,
        })
    }

    /// Grid side this copy was packed for.
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// Features per encoded frame (the third convolution's channels per pooled region).
    pub fn features(&self) -> usize {
        self.conv[2].cout * self.map_pool * self.map_pool
    }

    /// Outputs per predicted step (2, or 4 with velocity).
    pub fn per_step(&self) -> usize {
        self.per_step
    }

    /// What a [`Scratch`] was laid out for (its zero borders depend on all of it).
    fn scratch_key(&self) -> [usize; 8] {
        let [a, b, c] = &self.conv;
        [self.sides[0], self.sides[1], self.sides[2], a.cout_pad, b.cout_pad, c.cout_pad, b.k, c.k]
    }

    fn scratch(&self) -> Scratch {
        let pad = |i: usize| self.conv[i].k / 2;
        let a = (self.sides[0] + 2 * pad(1)).pow(2) * self.conv[0].cout_pad;
        let b = (self.sides[1] + 2 * pad(2)).pow(2) * self.conv[1].cout_pad;
        let c = self.sides[2].pow(2) * self.conv[2].cout_pad;
        let acc = self.sides[0].pow(2) * self.conv[0].cout_pad;
        let touched = [vec![false; self.sides[0].pow(2)], vec![false; self.sides[1].pow(2)]];
        Scratch {
            acc: vec![0.0; acc],
            a: vec![0.0; a],
            b: vec![0.0; b],
            c: vec![0.0; c],
            touched,
            list: Vec::new(),
            cols: Vec::new(),
        }
    }

    /// Encodes binary grids given by their occupied cells (row-major `r · cells + c`,
    /// each once, as [`crate::occupied_frames`] lists them; indices past the grid are
    /// ignored) into features `[frames, features()]`.
    pub fn encode(&self, frames: &[Vec<usize>]) -> Vec<f32> {
        let c = self.features();
        let mut out = vec![0.0f32; frames.len() * c];
        let empty = Vec::new();
        let one = |dst: &mut [f32], occupied: &Vec<usize>| {
            let occupied = if self.map_input { occupied } else { &empty }; // the no-map ablation
            SCRATCH.with_borrow_mut(|slot| {
                let key = self.scratch_key();
                let scratch = match slot {
                    Some((k, s)) if *k == key => s,
                    _ => &mut slot.insert((key, self.scratch())).1,
                };
                self.isa.run(Encode { net: self, occupied, scratch, out: dst })
            })
        };
        if frames.len() < PARALLEL_FROM {
            // A serving pass's few new frames: no hand-off to the thread pool.
            out.chunks_mut(c).zip(frames).for_each(|(d, f)| one(d, f));
        } else {
            out.par_chunks_mut(c).zip(frames.par_iter()).for_each(|(d, f)| one(d, f));
        }
        out
    }

    /// Runs the LSTM and the head over per-step features `[batch, steps, features() + width]`
    /// (`width`: the model's scalars and optional inputs)
    /// (row-major) and returns `[batch, horizon, per_step]`.
    pub fn forward_features(&self, features: &[f32], batch: usize, steps: usize) -> Result<Vec<f32>, ModelError> {
        let d = self.gates_x.d_in;
        if features.len() != batch * steps * d || steps == 0 {
            return Err(ModelError::Shape(format!("features have {} values, expected {batch} × {steps} × {d}", features.len())));
        }
        if let Some(i) = features.iter().position(|v| !v.is_finite()) {
            // The SIMD clamp in tanh would turn a NaN into ±1 on some instruction sets.
            return Err(ModelError::Shape(format!("feature {i} is not finite ({})", features[i])));
        }
        let y = self.horizon * self.per_step;
        let mut out = vec![0.0f32; batch * y];
        let one = |dst: &mut [f32], window: &[f32]| self.isa.run(Lstm { net: self, window, steps, out: dst });
        if batch < PARALLEL_FROM {
            out.chunks_mut(y).zip(features.chunks(steps * d)).for_each(|(o, w)| one(o, w));
        } else {
            out.par_chunks_mut(y).zip(features.par_chunks(steps * d)).for_each(|(o, w)| one(o, w));
        }
        Ok(out)
    }
}

/// Frames or windows below which a call runs on the calling thread: waking the pool
/// costs more than a few ~30–50 µs items, and a server's other threads (the transport)
/// need the cores (measured: 500 robots at 10 Hz on 2 cores, rayon's hand-offs for
/// passes of 2–10 robots took a fifth of the CPU).
const PARALLEL_FROM: usize = 16;

struct Encode<'a> {
    net: &'a CpuCnnLstm,
    occupied: &'a [usize],
    scratch: &'a mut Scratch,
    out: &'a mut [f32],
}

impl WithSimd for Encode<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Encode { net, occupied, scratch, out } = self;
        let [l1, l2, l3] = &net.conv;
        let [s1, s2, s3] = net.sides;
        let cells = net.cells;
        // First convolution: each occupied cell adds its kernel taps to the outputs
        // that see it (output row oy sees input row 2·oy + ky − p1, so only taps of
        // one parity reach a given cell).
        let (p1, p2, p3) = (l1.k / 2, l2.k / 2, l3.k / 2);
        let (row_a, c1) = (s1 + 2 * p2, l1.cout_pad);
        let acc = &mut scratch.acc;
        for &cell in occupied {
            let (r, c) = (cell / cells, cell % cells);
            if r >= cells {
                continue;
            }
            let mut ky = (r + p1) % 2;
            while ky < l1.k && ky <= r + p1 {
                let oy = (r + p1 - ky) / 2;
                if oy < s1 {
                    let mut kx = (c + p1) % 2;
                    while kx < l1.k && kx <= c + p1 {
                        let ox = (c + p1 - kx) / 2;
                        if ox < s1 {
                            let at = (oy * s1 + ox) * c1;
                            add_into(simd, &mut acc[at..at + c1], &l1.w[(ky * l1.k + kx) * c1..][..c1]);
                            scratch.touched[0][oy * s1 + ox] = true;
                        }
                        kx += 2;
                    }
                }
                ky += 2;
            }
        }
        // Bias and ReLU into the second convolution's padded input; the sums are reset.
        let zero = simd.splat_f32s(0.0);
        for (oy, sums) in acc.chunks_exact_mut(s1 * c1).enumerate() {
            let start = ((oy + p2) * row_a + p2) * c1;
            let (dv, dt) = S::as_mut_simd_f32s(&mut scratch.a[start..start + s1 * c1]);
            let (sv, st) = S::as_mut_simd_f32s(sums);
            let (bv, bt) = S::as_simd_f32s(&net.bias_row);
            for ((d, v), b) in dv.iter_mut().zip(sv.iter_mut()).zip(bv) {
                *d = simd.max_f32s(simd.add_f32s(*v, *b), zero);
                *v = zero;
            }
            for ((d, v), b) in dt.iter_mut().zip(st.iter_mut()).zip(bt) {
                *d = (*v + b).max(0.0);
                *v = 0.0;
            }
        }
        // Second convolution, ReLU, into the third's padded input.
        // Only where a window sees an occupied cell's taps or the padding; the rest is
        // the background's constant.
        let row_b = s2 + 2 * p3;
        let nv2 = l2.cout_pad / S::F32_LANES;
        let [t1, t2] = &mut scratch.touched;
        needed((&mut scratch.list, &mut scratch.cols), t1, s1, s2, l2.k, Some(t2));
        t1.iter_mut().for_each(|t| *t = false);
        let (b, _) = S::as_mut_simd_f32s(&mut scratch.b);
        let (bg2, _) = S::as_simd_f32s(&net.background[0]);
        for (i, need) in t2.iter().enumerate() {
            if !need {
                let at = ((p3 + i / s2) * row_b + p3 + i % s2) * nv2;
                b[at..at + nv2].copy_from_slice(&bg2[..nv2]);
            }
        }
        conv_layer_at(simd, l2, &scratch.a, row_a, s2, &mut b[(p3 * row_b + p3) * nv2..], row_b, Some(&scratch.list));
        // Third convolution, ReLU, then global average pooling.
        let nv3 = l3.cout_pad / S::F32_LANES;
        needed((&mut scratch.list, &mut scratch.cols), t2, s2, s3, l3.k, None);
        t2.iter_mut().for_each(|t| *t = false);
        let (c, _) = S::as_mut_simd_f32s(&mut scratch.c);
        let (bg3, _) = S::as_simd_f32s(&net.background[1]);
        c[..s3 * s3 * nv3].chunks_exact_mut(nv3).for_each(|px| px.copy_from_slice(&bg3[..nv3]));
        conv_layer_at(simd, l3, &scratch.b, row_b, s3, c, s3, Some(&scratch.list));
        pool_into(simd, &scratch.c, s3, l3.cout_pad, l3.cout, net.map_pool, out);
    }
}

/// `out = init + x · W` for a packed linear layer (`init` is its bias, or the
/// precomputed input projection), output vectors four at a time in registers.
#[inline(always)]
fn dense<S: Simd>(simd: S, x: &[f32], layer: &DenseLayer, init: &[f32], out: &mut [f32]) {
    let nvec = layer.d_out_pad / S::F32_LANES;
    let (w, _) = S::as_simd_f32s(&layer.w);
    let (init, _) = S::as_simd_f32s(init);
    let (out, _) = S::as_mut_simd_f32s(out);
    let mut v0 = 0;
    while v0 + 4 <= nvec {
        let mut acc: [S::f32s; 4] = std::array::from_fn(|i| init[v0 + i]);
        for (i, &xi) in x.iter().enumerate().take(layer.d_in) {
            let xs = simd.splat_f32s(xi);
            let wr = &w[i * nvec + v0..][..4];
            for q in 0..4 {
                acc[q] = simd.mul_add_e_f32s(xs, wr[q], acc[q]);
            }
        }
        out[v0..v0 + 4].copy_from_slice(&acc);
        v0 += 4;
    }
    while v0 < nvec {
        let mut acc = init[v0];
        for (i, &xi) in x.iter().enumerate().take(layer.d_in) {
            acc = simd.mul_add_e_f32s(simd.splat_f32s(xi), w[i * nvec + v0], acc);
        }
        out[v0] = acc;
        v0 += 1;
    }
}

struct Lstm<'a> {
    net: &'a CpuCnnLstm,
    window: &'a [f32],
    steps: usize,
    out: &'a mut [f32],
}

/// `tanh` as a rational function (the odd 13/6 minimax fit Eigen uses for float):
/// within 3e-7 of the exact value everywhere, branch-free and vectorisable.
mod rational_tanh {
    pub const CLAMP: f32 = 7.998_811_7;
    pub const ALPHA: [f32; 7] =
        [4.893_524_6e-3, 6.372_619_3e-4, 1.485_722_4e-5, 5.122_297e-8, -8.604_672e-11, 2.000_188e-13, -2.760_768_5e-16];
    pub const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
}

#[inline(always)]
fn tanh_s<S: Simd>(simd: S, x: S::f32s) -> S::f32s {
    use rational_tanh::{ALPHA, BETA, CLAMP};
    let x = simd.min_f32s(simd.max_f32s(x, simd.splat_f32s(-CLAMP)), simd.splat_f32s(CLAMP));
    let x2 = simd.mul_f32s(x, x);
    let mut p = simd.splat_f32s(ALPHA[6]);
    for a in ALPHA[..6].iter().rev() {
        p = simd.mul_add_e_f32s(x2, p, simd.splat_f32s(*a));
    }
    let mut q = simd.splat_f32s(BETA[3]);
    for b in BETA[..3].iter().rev() {
        q = simd.mul_add_e_f32s(x2, q, simd.splat_f32s(*b));
    }
    simd.div_f32s(simd.mul_f32s(x, p), q)
}

/// `sigmoid(x) = (1 + tanh(x / 2)) / 2`.
#[inline(always)]
fn sigmoid_s<S: Simd>(simd: S, x: S::f32s) -> S::f32s {
    let half = simd.splat_f32s(0.5);
    simd.mul_add_e_f32s(tanh_s(simd, simd.mul_f32s(x, half)), half, half)
}

/// Scalar [`tanh_s`] (the same function, for hidden sizes that are not a multiple
/// of the SIMD width).
fn tanh_1(x: f32) -> f32 {
    use rational_tanh::{ALPHA, BETA, CLAMP};
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let p = ALPHA[..6].iter().rev().fold(ALPHA[6], |p, a| x2 * p + a);
    let q = BETA[..3].iter().rev().fold(BETA[3], |q, b| x2 * q + b);
    x * p / q
}

fn sigmoid_1(x: f32) -> f32 {
    0.5 + 0.5 * tanh_1(0.5 * x)
}

impl WithSimd for Lstm<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Lstm { net, window, steps, out } = self;
        let (d, g4, hd) = (net.gates_x.d_in, net.gates_x.d_out_pad, net.hidden);
        let mut xg = vec![0.0f32; steps * g4];
        for (x, dst) in window.chunks_exact(d).zip(xg.chunks_exact_mut(g4)) {
            dense(simd, x, &net.gates_x, &net.gates_x.b, dst);
        }
        let mut h = vec![0.0f32; hd];
        let mut c = vec![0.0f32; hd];
        let mut g = vec![0.0f32; g4];
        let lanes = S::F32_LANES;
        for x in xg.chunks_exact(g4) {
            dense(simd, &h, &net.gates_h, x, &mut g);
            if hd.is_multiple_of(lanes) {
                let (gv, _) = S::as_simd_f32s(&g);
                let (hv, _) = S::as_mut_simd_f32s(&mut h);
                let (cv, _) = S::as_mut_simd_f32s(&mut c);
                let n = hd / lanes;
                for (j, (hj, cj)) in hv.iter_mut().zip(cv.iter_mut()).enumerate() {
                    let i = sigmoid_s(simd, gv[j]);
                    let f = sigmoid_s(simd, gv[n + j]);
                    let gg = tanh_s(simd, gv[2 * n + j]);
                    let o = sigmoid_s(simd, gv[3 * n + j]);
                    *cj = simd.mul_add_e_f32s(f, *cj, simd.mul_f32s(i, gg));
                    *hj = simd.mul_f32s(o, tanh_s(simd, *cj));
                }
            } else {
                for j in 0..hd {
                    let i = sigmoid_1(g[j]);
                    let f = sigmoid_1(g[hd + j]);
                    let gg = tanh_1(g[2 * hd + j]);
                    let o = sigmoid_1(g[3 * hd + j]);
                    c[j] = f * c[j] + i * gg;
                    h[j] = o * tanh_1(c[j]);
                }
            }
        }
        let mut y = vec![0.0f32; net.head.d_out_pad];
        // With a head skip, the head reads the last step's scalars and inputs beside the state.
        h.extend_from_slice(&window[window.len() - net.head_skip..]);
        dense(simd, &h, &net.head, &net.head.b, &mut y);
        let n = out.len();
        out.copy_from_slice(&y[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cnn_lstm::CnnLstmConfig;
    use burn::tensor::{Device, Tensor, TensorData};

    fn frames(cells: usize, n: usize) -> Vec<Vec<usize>> {
        // Empty, the corners and a few cells, a dense blob, then pseudo-random sparse ones.
        let mut f: Vec<Vec<usize>> = vec![vec![], vec![0, cells - 1, cells * cells - 1, cells * (cells - 1), cells * 7 + 3]];
        f.push((0..cells * cells).filter(|i| (i % 7 == 0) || (i / cells == cells / 2)).collect());
        // A scan's walls: a row and an L, the rest of the grid empty (the background the
        // encoder writes instead of computing), then the empty grid again after them.
        f.push((0..cells).map(|c| (cells / 3) * cells + c).collect());
        f.push(
            (2..cells / 2)
                .map(|r| r * cells + cells - 3)
                .chain((cells / 2..cells - 1).map(|c| (cells / 2) * cells + c))
                .collect(),
        );
        f.push(vec![]);
        let mut s = 12345u64;
        while f.len() < n {
            let mut occ = Vec::new();
            for i in 0..cells * cells {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if (s >> 33).is_multiple_of(19) {
                    occ.push(i);
                }
            }
            f.push(occ);
        }
        f.truncate(n);
        f
    }

    fn dense_maps(frames: &[Vec<usize>], cells: usize) -> Vec<f32> {
        let mut m = vec![0.0f32; frames.len() * cells * cells];
        frames.iter().enumerate().for_each(|(k, occ)| occ.iter().for_each(|&i| m[k * cells * cells + i] = 1.0));
        m
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: lengths");
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-5 * (1.0 + x.abs()), "{what}[{i}]: burn {x} cpu {y}");
        }
    }

    #[test]
    fn the_cpu_path_equals_burns_forward() {
        let device = Device::flex();
        device.seed(4);
        let configs = [
            CnnLstmConfig::new(),
            CnnLstmConfig::new().with_map_cells(21).with_kernels([3, 3, 3]),
            // Widths that are not multiples of the SIMD width, a velocity head.
            CnnLstmConfig::new().with_map_cells(20).with_channels([6, 12, 20]).with_hidden(30).with_predict_velocity(true),
            // The uncertainty head: its covariance outputs carry COVARIANCE_GAIN.
            CnnLstmConfig::new().with_map_cells(20).with_uncertainty(true).with_predict_velocity(true),
            // The head reading the last step's values beside the state; with inputs (17 a step).
            CnnLstmConfig::new().with_map_cells(20).with_head_skip(true),
            CnnLstmConfig::new().with_map_cells(20).with_scalar_features(17).with_head_skip(true).with_uncertainty(true),
        ];
        for cfg in configs {
            let cells = cfg.map_cells;
            let model = cfg.init(&device);
            let best = CpuCnnLstm::from_model(&model, cells).expect("packs");
            for isa in Isa::available() {
                check_against_burn(&model, &cfg, &CpuCnnLstm { isa, ..best.clone() });
            }
        }
    }

    fn check_against_burn(model: &CnnLstm, cfg: &CnnLstmConfig, cpu: &CpuCnnLstm) {
        let device = Device::flex();
        let cells = cfg.map_cells;
        let b = 2;
        let fr = frames(cells, b * cfg.past);
        let maps = dense_maps(&fr, cells);
        let x = Tensor::<4>::from_data(TensorData::new(maps.clone(), [fr.len(), 1, cells, cells]), &device);
        let enc_burn: Vec<f32> = model.encode_frames(x).into_data().try_to_vec().unwrap();
        let enc_cpu = cpu.encode(&fr);
        close(&enc_burn, &enc_cpu, &format!("{:?} features", cpu.isa));
        // One frame a call, as a serving tick encodes, through the same thread's buffers.
        let one_by_one: Vec<f32> = fr.iter().flat_map(|f| cpu.encode(std::slice::from_ref(f))).collect();
        close(&enc_burn, &one_by_one, &format!("{:?} features one by one", cpu.isa));

        let scalars: Vec<f32> = (0..b * cfg.past * cfg.scalar_features).map(|i| ((i % 11) as f32 - 5.0) / 3.0).collect();
        let m = Tensor::<4>::from_data(TensorData::new(maps, [b, cfg.past, cells, cells]), &device);
        let s = Tensor::<3>::from_data(TensorData::new(scalars.clone(), [b, cfg.past, cfg.scalar_features]), &device);
        let out_burn: Vec<f32> = model.forward(m, s).into_data().try_to_vec().unwrap();
        let c = cpu.features();
        let mut feats = Vec::new();
        for t in 0..b * cfg.past {
            feats.extend_from_slice(&enc_cpu[t * c..(t + 1) * c]);
            feats.extend_from_slice(&scalars[t * cfg.scalar_features..(t + 1) * cfg.scalar_features]);
        }
        let out_cpu = cpu.forward_features(&feats, b, cfg.past).unwrap();
        close(&out_burn, &out_cpu, &format!("{:?} output", cpu.isa));
    }

    #[test]
    fn cells_past_the_grid_are_ignored_and_shapes_are_checked() {
        let device = Device::flex();
        let model = CnnLstmConfig::new().with_map_cells(20).init(&device);
        let cpu = CpuCnnLstm::from_model(&model, 20).unwrap();
        assert_eq!(cpu.encode(&[vec![3, 400, 10_000]]), cpu.encode(&[vec![3]]));
        let e = cpu.forward_features(&[0.0; 7], 1, 20).unwrap_err();
        assert!(e.to_string().contains("expected 1 × 20 × 44"), "{e}");
    }

    #[test]
    fn layers_this_path_does_not_compute_are_refused() {
        let device = Device::flex();
        let fresh = || CnnLstmConfig::new().with_map_cells(20).init(&device);
        let (mut a, mut b, mut c) = (fresh(), fresh(), fresh());
        (a.conv2.stride, b.conv3.dilation) = ([1, 1], [2, 2]);
        c.per_step = 4; // a head that does not give horizon × per_step outputs
        assert!([a, b, c].iter().all(|m| CpuCnnLstm::from_model(m, 20).is_none()));
    }

    #[test]
    fn models_of_different_widths_share_a_thread_safely() {
        // Same grid and kernels, conv3 of 32 then 64 channels then 32 again, on one
        // thread: each must get buffers of its own layout (thread-local scratch).
        let device = Device::flex();
        device.seed(11);
        let narrow = CnnLstmConfig::new().with_map_cells(20).init(&device);
        let wide = CnnLstmConfig::new().with_map_cells(20).with_channels([8, 16, 64]).init(&device);
        let fr = vec![frames(20, 4).swap_remove(3)];
        let x = || Tensor::<4>::from_data(TensorData::new(dense_maps(&fr, 20), [1, 1, 20, 20]), &device);
        let (n, w) = (CpuCnnLstm::from_model(&narrow, 20).unwrap(), CpuCnnLstm::from_model(&wide, 20).unwrap());
        let first = n.encode(&fr);
        close(&wide.encode_frames(x()).into_data().try_to_vec::<f32>().unwrap(), &w.encode(&fr), "wide");
        assert_eq!(n.encode(&fr), first);
        close(&narrow.encode_frames(x()).into_data().try_to_vec::<f32>().unwrap(), &first, "narrow");
    }

    #[test]
    fn non_finite_features_are_an_error_on_every_path() {
        let device = Device::flex();
        let cpu = CpuCnnLstm::from_model(&CnnLstmConfig::new().with_map_cells(20).init(&device), 20).unwrap();
        let mut feats = vec![0.1f32; 20 * 44];
        feats[17] = f32::NAN;
        for isa in Isa::available() {
            let e = CpuCnnLstm { isa, ..cpu.clone() }.forward_features(&feats, 1, 20).unwrap_err();
            assert!(e.to_string().contains("feature 17"), "{e}");
        }
    }
}
