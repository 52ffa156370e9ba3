//! The encoder's training step on the CPU, by hand: its forward keeps the
//! activations, its backward gives every convolution's weight and bias gradient and
//! the gradient of nothing else (the grids are inputs). Burn's autodiff runs the rest
//! of the network (the LSTM, the head, the loss) from the encoded features, and the
//! two meet at the features' gradient ([`crate::train`]).
//!
//! The forward is the inference path's ([`pia_model::kernels`]): the first
//! convolution scatters its kernel from the grid's non-zero cells, the others are
//! direct stride-2 convolutions, channels-last, with the output channels in SIMD
//! registers. The backward mirrors it:
//!
//! - **weight gradients** of the second and third convolutions: for each kernel tap
//!   a sum over output positions of input value × output gradient, a block of input
//!   channels and every output channel held in registers;
//! - **input gradients** (for the layer below): each output position's gradient
//!   spread back over its window through the transposed weights, input channels in
//!   SIMD lanes; positions whose gradient is all zero (ReLU) are skipped;
//! - **the first convolution's weight gradient** is a sum over the grid's non-zero
//!   cells only, and no gradient is formed for the grid itself.
//!
//! Frames run in parallel in tasks of a fixed size whose partial sums are added in
//! order, so the gradients do not depend on the number of threads.

use burn::nn::conv::Conv2d;
use pia_model::CnnLstm;
use pia_model::kernels::{Geometry, Isa, PackedConv, add_into, conv_layer_at, conv_side, pack_conv, pool_backward, pool_into};
use pulp::{Simd, WithSimd};
use rayon::prelude::*;

use crate::error::TrainError;

/// Frames per parallel task of the backward.
const FRAMES_PER_TASK: usize = 8;

/// The encoder's gradients, in Burn's layout: weights `[cout, cin, k, k]`, biases `[cout]`.
#[derive(Debug, Clone, PartialEq)]
pub struct EncoderGrads {
    /// Each convolution's weight gradient.
    pub weight: [Vec<f32>; 3],
    /// Each convolution's bias gradient.
    pub bias: [Vec<f32>; 3],
}

/// The encoder of a [`CnnLstm`] for training on the CPU (see the module docs).
#[derive(Debug, Clone)]
pub struct CpuEncoder {
    cells: usize,
    conv: [PackedConv; 3],
    /// Real input channels of each convolution (Burn's `cin`).
    cin_real: [usize; 3],
    /// Layers 2 and 3 transposed for the input gradient: `wt[ky][kx][co][ci]`, `co`
    /// over the real output channels, `ci` over the stored input channels.
    wt: [Vec<f32>; 2],
    /// The first convolution's bias repeated for a row of outputs.
    bias_row: Vec<f32>,
    /// Output side of each convolution.
    sides: [usize; 3],
    isa: Isa,
    /// What the last forward kept: frames, non-zero cells, activations.
    saved: Saved,
    /// [`pia_model::CnnLstmConfig::map_input`]: without it every grid is the empty one.
    map_input: bool,
    /// [`pia_model::CnnLstmConfig::map_pool`]: regions a side of the features.
    map_pool: usize,
}

/// Activations of the last forward, per frame: the first and second convolutions'
/// ReLU outputs inside the next layer's zero padding (never written), the third's.
#[derive(Debug, Clone, Default)]
struct Saved {
    frames: usize,
    nonzero: Vec<Vec<(usize, f32)>>,
    a: [Vec<f32>; 3],
}

impl CpuEncoder {
    /// The encoder of `model` for grids of `cells × cells`; `None` when a convolution
    /// is not one these kernels compute (the inference path's conditions).
    pub fn from_model(model: &CnnLstm, cells: usize) -> Option<Self> {
        let mut enc = Self {
            cells,
            conv: pack(model.convolutions())?,
            cin_real: [0; 3],
            wt: [Vec::new(), Vec::new()],
            bias_row: Vec::new(),
            sides: [0; 3],
            isa: Isa::Best,
            saved: Saved::default(),
            map_input: model.reads_map(),
            map_pool: model.map_pool(),
        };
        let s0 = conv_side(cells, enc.conv[0].k)?;
        let s1 = conv_side(s0, enc.conv[1].k)?;
        let s2 = conv_side(s1, enc.conv[2].k)?;
        if cells == 0 || !(1..=s2).contains(&enc.map_pool) {
            return None;
        }
        enc.sides = [s0, s1, s2];
        enc.cin_real = model.convolutions().map(|c| c.weight.val().dims()[1]);
        enc.transpose();
        Some(enc)
    }

    /// Takes `model`'s current weights (after an optimiser step); `false` if its
    /// convolutions changed shape.
    pub fn load(&mut self, model: &CnnLstm) -> bool {
        match pack(model.convolutions()) {
            Some(conv)
                if conv
                    .iter()
                    .zip(&self.conv)
                    .all(|(a, b)| (a.k, a.cin, a.cout, a.cout_pad) == (b.k, b.cin, b.cout, b.cout_pad)) =>
            {
                self.conv = conv;
                self.transpose();
                true
            }
            _ => false,
        }
    }

    /// Runs the kernels with a fixed instruction set (the tests cover each).
    pub fn with_isa(mut self, isa: Isa) -> Self {
        self.isa = isa;
        self
    }

    /// Features per frame (the third convolution's channels per pooled region).
    pub fn features(&self) -> usize {
        self.conv[2].cout * self.map_pool * self.map_pool
    }

    fn transpose(&mut self) {
        for (l, wt) in self.wt.iter_mut().enumerate() {
            let c = &self.conv[l + 1];
            let taps = c.k * c.k;
            wt.clear();
            wt.resize(taps * c.cout * c.cin, 0.0);
            for tap in 0..taps {
                for ci in 0..c.cin {
                    for co in 0..c.cout {
                        wt[(tap * c.cout + co) * c.cin + ci] = c.w[(tap * c.cin + ci) * c.cout_pad + co];
                    }
                }
            }
        }
        let c0 = &self.conv[0];
        self.bias_row = c0.b.repeat(self.sides[0]);
    }

    /// Padded rows and sizes per frame of the three saved activations.
    fn layout(&self) -> ([usize; 2], [usize; 3]) {
        let [s0, s1, s2] = self.sides;
        let row0 = s0 + 2 * (self.conv[1].k / 2);
        let row1 = s1 + 2 * (self.conv[2].k / 2);
        (
            [row0, row1],
            [row0 * row0 * self.conv[0].cout_pad, row1 * row1 * self.conv[1].cout_pad, s2 * s2 * self.conv[2].cout_pad],
        )
    }

    /// Encodes `frames` grids (`maps`: `frames × cells²`, row-major) into features
    /// `[frames, features()]`, keeping what [`CpuEncoder::backward`] needs.
    pub fn forward(&mut self, maps: &[f32]) -> Result<Vec<f32>, TrainError> {
        let plane = self.cells * self.cells;
        if !maps.len().is_multiple_of(plane) {
            return Err(TrainError::Data(format!("{} map values are not whole {}² grids", maps.len(), self.cells)));
        }
        if let Some(i) = maps.iter().position(|v| !v.is_finite()) {
            return Err(TrainError::Data(format!("map value {i} is not finite ({})", maps[i])));
        }
        let map_input = self.map_input;
        Ok(self.forward_nonzero(maps.len() / plane, |f, nz| {
            // The no-map ablation: every grid is the empty one.
            nz.extend(
                maps[f * plane..(f + 1) * plane]
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| map_input && **v != 0.0)
                    .map(|(i, v)| (i, *v)),
            )
        }))
    }

    /// As [`CpuEncoder::forward`], for binary grids given by their occupied cells (one
    /// list per frame, each cell `< cells²`, as [`pia_window::occupied_cells`] reads them
    /// from the packed grid): no dense grid is made.
    pub fn forward_cells(&mut self, frames: &[Vec<usize>]) -> Result<Vec<f32>, TrainError> {
        let plane = self.cells * self.cells;
        if let Some(&bad) = frames.iter().flatten().find(|&&c| c >= plane) {
            return Err(TrainError::Data(format!("occupied cell {bad} is outside the {0} × {0} grid", self.cells)));
        }
        let map_input = self.map_input;
        Ok(self.forward_nonzero(frames.len(), |f, nz| nz.extend(frames[f].iter().filter(|_| map_input).map(|&c| (c, 1.0)))))
    }

    /// The forward pass of `frames` grids, each given by `nonzero(frame, list)` filling
    /// its (cell, value) pairs.
    fn forward_nonzero(&mut self, frames: usize, nonzero: impl Fn(usize, &mut Vec<(usize, f32)>) + Sync) -> Vec<f32> {
        let (_, sizes) = self.layout();
        let mut saved = std::mem::take(&mut self.saved);
        saved.frames = frames;
        saved.nonzero.resize_with(frames, Vec::new);
        for (a, n) in saved.a.iter_mut().zip(sizes) {
            // Grown with zeros; the padding of a reused buffer was never written.
            if a.len() < frames * n {
                a.resize(frames * n, 0.0);
            }
        }
        let c = self.features();
        let mut out = vec![0.0f32; frames * c];
        let [a0, a1, a2] = &mut saved.a;
        out.par_chunks_mut(c)
            .zip(saved.nonzero[..frames].par_iter_mut().enumerate())
            .zip(a0.par_chunks_mut(sizes[0]).zip(a1.par_chunks_mut(sizes[1])).zip(a2.par_chunks_mut(sizes[2])))
            .for_each(|((feat, (f, nz)), ((a0, a1), a2))| {
                nz.clear();
                nonzero(f, nz);
                self.isa.run(Forward { enc: self, nonzero: nz, a: [a0, a1, a2], out: feat });
            });
        self.saved = saved;
        out
    }

    /// The gradients of every convolution's weights and bias given the features'
    /// gradient `[frames, features()]` of the last [`CpuEncoder::forward`].
    pub fn backward(&self, grad: &[f32]) -> Result<EncoderGrads, TrainError> {
        let (frames, c) = (self.saved.frames, self.features());
        if grad.len() != frames * c {
            return Err(TrainError::Data(format!("{} feature gradients for {frames} frames of {c}", grad.len())));
        }
        let (_, sizes) = self.layout();
        let tasks: Vec<Partial> = (0..frames.div_ceil(FRAMES_PER_TASK))
            .into_par_iter()
            .map(|t| {
                let mut part = Partial::new(&self.conv, sizes);
                for f in t * FRAMES_PER_TASK..((t + 1) * FRAMES_PER_TASK).min(frames) {
                    let a = [0, 1, 2].map(|l| &self.saved.a[l][f * sizes[l]..(f + 1) * sizes[l]]);
                    self.isa.run(Backward {
                        enc: self,
                        nonzero: &self.saved.nonzero[f],
                        a,
                        grad: &grad[f * c..(f + 1) * c],
                        part: &mut part,
                    });
                }
                part
            })
            .collect();
        let mut sum = Partial::new(&self.conv, [0; 3]);
        for t in &tasks {
            for (s, p) in sum.dw.iter_mut().chain(sum.db.iter_mut()).zip(t.dw.iter().chain(&t.db)) {
                s.iter_mut().zip(p).for_each(|(s, p)| *s += p);
            }
        }
        Ok(self.unpack(sum))
    }

    /// The packed sums in Burn's layout.
    fn unpack(&self, sum: Partial) -> EncoderGrads {
        let weight = [0, 1, 2].map(|l| {
            let (c, cin) = (&self.conv[l], self.cin_real[l]);
            let k = c.k;
            let mut w = vec![0.0f32; c.cout * cin * k * k];
            for co in 0..c.cout {
                for ci in 0..cin {
                    for tap in 0..k * k {
                        w[(co * cin + ci) * k * k + tap] = sum.dw[l][(tap * c.cin + ci) * c.cout_pad + co];
                    }
                }
            }
            w
        });
        let bias = [0, 1, 2].map(|l| sum.db[l][..self.conv[l].cout].to_vec());
        EncoderGrads { weight, bias }
    }
}

fn pack(conv: [&Conv2d; 3]) -> Option<[PackedConv; 3]> {
    let cout = |c: &Conv2d| c.weight.val().dims()[0];
    let c0 = pack_conv(conv[0], 1, 1, false)?;
    let c1 = pack_conv(conv[1], cout(conv[0]), c0.cout_pad, true)?;
    let c2 = pack_conv(conv[2], cout(conv[1]), c1.cout_pad, true)?;
    Some([c0, c1, c2])
}

/// One task's sums, packed like the weights (`[tap][ci][co_pad]`), with its buffers
/// for the input gradients of layers 2 and 3 (zero between frames).
struct Partial {
    dw: [Vec<f32>; 3],
    db: [Vec<f32>; 3],
    d: [Vec<f32>; 2],
    g2: Vec<f32>,
}

impl Partial {
    fn new(conv: &[PackedConv; 3], sizes: [usize; 3]) -> Self {
        Partial {
            dw: [0, 1, 2].map(|l| vec![0.0; conv[l].k * conv[l].k * conv[l].cin * conv[l].cout_pad]),
            db: [0, 1, 2].map(|l| vec![0.0; conv[l].cout_pad]),
            d: [vec![0.0; sizes[0]], vec![0.0; sizes[1]]],
            g2: vec![0.0; sizes[2]],
        }
    }
}

/// The taps of the first convolution that a grid cell `(r, c)` reaches, with the
/// output they reach: `(tap, oy, ox)`.
fn first_taps(r: usize, c: usize, k: usize, side: usize, mut each: impl FnMut(usize, usize, usize)) {
    let p = k / 2;
    let mut ky = (r + p) % 2;
    while ky < k && ky <= r + p {
        let oy = (r + p - ky) / 2;
        if oy < side {
            let mut kx = (c + p) % 2;
            while kx < k && kx <= c + p {
                let ox = (c + p - kx) / 2;
                if ox < side {
                    each(ky * k + kx, oy, ox);
                }
                kx += 2;
            }
        }
        ky += 2;
    }
}

/// `dst += a · src`, element-wise.
#[inline(always)]
fn axpy<S: Simd>(simd: S, a: f32, dst: &mut [f32], src: &[f32]) {
    if a == 1.0 {
        return add_into(simd, dst, src);
    }
    let av = simd.splat_f32s(a);
    let (dv, dt) = S::as_mut_simd_f32s(dst);
    let (sv, st) = S::as_simd_f32s(src);
    for (d, s) in dv.iter_mut().zip(sv) {
        *d = simd.mul_add_e_f32s(av, *s, *d);
    }
    for (d, s) in dt.iter_mut().zip(st) {
        *d += a * s;
    }
}

struct Forward<'a> {
    enc: &'a CpuEncoder,
    nonzero: &'a [(usize, f32)],
    a: [&'a mut [f32]; 3],
    out: &'a mut [f32],
}

impl WithSimd for Forward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Forward { enc, nonzero, a: [a0, a1, a2], out } = self;
        let [l0, l1, l2] = &enc.conv;
        let [s0, s1, s2] = enc.sides;
        let ([row0, row1], _) = enc.layout();
        let (p1, p2, c0) = (l1.k / 2, l2.k / 2, l0.cout_pad);
        for oy in 0..s0 {
            a0[((oy + p1) * row0 + p1) * c0..][..s0 * c0].fill(0.0);
        }
        for &(cell, v) in nonzero {
            first_taps(cell / enc.cells, cell % enc.cells, l0.k, s0, |tap, oy, ox| {
                let at = ((oy + p1) * row0 + ox + p1) * c0;
                axpy(simd, v, &mut a0[at..at + c0], &l0.w[tap * c0..][..c0]);
            });
        }
        for oy in 0..s0 {
            let rowv = &mut a0[((oy + p1) * row0 + p1) * c0..][..s0 * c0];
            add_into(simd, rowv, &enc.bias_row);
            rowv.iter_mut().for_each(|v| *v = v.max(0.0));
        }
        let nv1 = l1.cout_pad / S::F32_LANES;
        let (b, _) = S::as_mut_simd_f32s(a1);
        conv_layer_at(simd, l1, a0, row0, s1, &mut b[(p2 * row1 + p2) * nv1..], row1, None);
        let (c, _) = S::as_mut_simd_f32s(a2);
        conv_layer_at(simd, l2, a1, row1, s2, c, s2, None);
        pool_into(simd, a2, s2, l2.cout_pad, l2.cout, enc.map_pool, out);
    }
}

struct Backward<'a> {
    enc: &'a CpuEncoder,
    nonzero: &'a [(usize, f32)],
    a: [&'a [f32]; 3],
    grad: &'a [f32],
    part: &'a mut Partial,
}

impl WithSimd for Backward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Backward { enc, nonzero, a: [a0, a1, a2], grad, part } = self;
        let [l0, l1, l2] = &enc.conv;
        let [s0, s1, s2] = enc.sides;
        let ([row0, row1], _) = enc.layout();
        let (p1, p2) = (l1.k / 2, l2.k / 2);
        let Partial { dw, db, d, g2 } = part;
        let [d0, d1] = d;
        // Third convolution: the pooling's gradient through its ReLU.
        pool_backward(a2, grad, s2, l2.cout_pad, l2.cout, enc.map_pool, g2);
        let geo2 = Geometry { row: row1, side: s2, cin: l2.cin, k: l2.k, row_out: s2 };
        layer_backward(simd, &geo2, l2, &enc.wt[1], a1, g2, &mut dw[2], &mut db[2], d1);
        // Second: its output's gradient is the interior of d1, through its ReLU.
        let inner1 = (p2 * row1 + p2) * l1.cout_pad;
        relu_mask(&mut d1[inner1..], &a1[inner1..], s1, row1 * l1.cout_pad, s1 * l1.cout_pad);
        let geo1 = Geometry { row: row0, side: s1, cin: l1.cin, k: l1.k, row_out: row1 };
        layer_backward(simd, &geo1, l1, &enc.wt[0], a0, &d1[inner1..], &mut dw[1], &mut db[1], d0);
        d1.fill(0.0);
        // First: a sum over the grid's non-zero cells.
        let c0 = l0.cout_pad;
        let inner0 = (p1 * row0 + p1) * c0;
        relu_mask(&mut d0[inner0..], &a0[inner0..], s0, row0 * c0, s0 * c0);
        for oy in 0..s0 {
            for px in d0[inner0 + oy * row0 * c0..][..s0 * c0].chunks_exact(c0) {
                add_into(simd, &mut db[0], px);
            }
        }
        for &(cell, v) in nonzero {
            first_taps(cell / enc.cells, cell % enc.cells, l0.k, s0, |tap, oy, ox| {
                let at = ((oy + p1) * row0 + ox + p1) * c0;
                axpy(simd, v, &mut dw[0][tap * c0..][..c0], &d0[at..at + c0]);
            });
        }
        d0.fill(0.0);
    }
}

/// Zeroes the gradients `d` where the ReLU's output `a` is not positive, over `rows`
/// rows of `len` values `stride` apart.
fn relu_mask(d: &mut [f32], a: &[f32], rows: usize, stride: usize, len: usize) {
    for r in 0..rows {
        for (g, x) in d[r * stride..][..len].iter_mut().zip(&a[r * stride..][..len]) {
            // A select, not a branch: it vectorises, and the ReLU's pattern is random.
            *g = if *x > 0.0 { *g } else { 0.0 };
        }
    }
}

/// One convolution's backward from its output's gradient `g` (masked by its ReLU;
/// output position `i` at `(i / side · row_out + i % side) · cout_pad`): adds the
/// weight and bias gradients, and the input gradient into `dinput` (laid out as the
/// padded `input`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn layer_backward<S: Simd>(
    simd: S,
    geo: &Geometry,
    layer: &PackedConv,
    wt: &[f32],
    input: &[f32],
    g: &[f32],
    dw: &mut [f32],
    db: &mut [f32],
    dinput: &mut [f32],
) {
    let cp = layer.cout_pad;
    // Each output position whose gradient is not all zero (after the ReLU most are
    // not): where its window starts in the input, and where its gradient is.
    let live: Vec<(usize, usize)> = (0..geo.side * geo.side)
        .map(|i| (geo.window(i), ((i / geo.side) * geo.row_out + i % geo.side) * cp))
        .filter(|&(_, at)| g[at..at + layer.cout].iter().any(|v| *v != 0.0))
        .collect();
    for &(_, at) in &live {
        add_into(simd, db, &g[at..at + cp]);
    }
    let (l, cin) = (S::F32_LANES, geo.cin);
    match cp / l {
        1 => weight_grad::<S, 1, 8>(simd, geo, input, g, &live, dw),
        2 => weight_grad::<S, 2, 5>(simd, geo, input, g, &live, dw),
        4 => weight_grad::<S, 4, 3>(simd, geo, input, g, &live, dw),
        8 => weight_grad::<S, 8, 1>(simd, geo, input, g, &live, dw),
        _ => weight_grad_any(geo, input, g, cp, &live, dw),
    }
    match (cin % l, cin / l) {
        (0, 1) => input_grad::<S, 1>(simd, geo, layer.cout, wt, g, &live, dinput),
        (0, 2) => input_grad::<S, 2>(simd, geo, layer.cout, wt, g, &live, dinput),
        (0, 4) => input_grad::<S, 4>(simd, geo, layer.cout, wt, g, &live, dinput),
        _ => input_grad_any(geo, layer.cout, wt, g, &live, dinput),
    }
}

/// `dw[tap][ci][..] += Σ_i input[window(i) + tap][ci] · g[i][..]`, blocks of `CB`
/// input channels and all `NV` output vectors in registers.
#[inline(always)]
fn weight_grad<S: Simd, const NV: usize, const CB: usize>(
    simd: S,
    geo: &Geometry,
    input: &[f32],
    g: &[f32],
    live: &[(usize, usize)],
    dw: &mut [f32],
) {
    let k = geo.k;
    for ky in 0..k {
        for kx in 0..k {
            let (tap, off) = (ky * k + kx, ky * geo.row + kx);
            let mut ci0 = 0;
            while ci0 + CB <= geo.cin {
                weight_block::<S, NV, CB>(simd, geo, input, g, live, off, ci0, &mut dw[tap * geo.cin * NV * S::F32_LANES..]);
                ci0 += CB;
            }
            while ci0 < geo.cin {
                weight_block::<S, NV, 1>(simd, geo, input, g, live, off, ci0, &mut dw[tap * geo.cin * NV * S::F32_LANES..]);
                ci0 += 1;
            }
        }
    }
}

/// One block of [`weight_grad`]: input channels `ci0..ci0 + CB` of one tap (`off`
/// cells from a window's start) into `dw_tap[ci][..]`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn weight_block<S: Simd, const NV: usize, const CB: usize>(
    simd: S,
    geo: &Geometry,
    input: &[f32],
    g: &[f32],
    live: &[(usize, usize)],
    off: usize,
    ci0: usize,
    dw_tap: &mut [f32],
) {
    let cin = geo.cin;
    let mut acc = [[simd.splat_f32s(0.0); NV]; CB];
    for &(win, at) in live {
        let (gv, _) = S::as_simd_f32s(&g[at..at + NV * S::F32_LANES]);
        let Ok(x) = <&[f32; CB]>::try_from(&input[(win + off) * cin + ci0..][..CB]) else {
            continue;
        };
        for j in 0..CB {
            let xs = simd.splat_f32s(x[j]);
            for v in 0..NV {
                acc[j][v] = simd.mul_add_e_f32s(xs, gv[v], acc[j][v]);
            }
        }
    }
    for (j, a) in acc.iter().enumerate() {
        let (dv, _) = S::as_mut_simd_f32s(&mut dw_tap[(ci0 + j) * NV * S::F32_LANES..][..NV * S::F32_LANES]);
        for (d, a) in dv.iter_mut().zip(a) {
            *d = simd.add_f32s(*d, *a);
        }
    }
}

/// [`weight_grad`] for any width (narrow SIMD or scalar lanes).
fn weight_grad_any(geo: &Geometry, input: &[f32], g: &[f32], cp: usize, live: &[(usize, usize)], dw: &mut [f32]) {
    let (k, cin) = (geo.k, geo.cin);
    for &(win, at) in live {
        let gr = &g[at..at + cp];
        for tap in 0..k * k {
            let x = &input[(win + (tap / k) * geo.row + tap % k) * cin..][..cin];
            for (ci, xv) in x.iter().enumerate() {
                for (d, gv) in dw[(tap * cin + ci) * cp..][..cp].iter_mut().zip(gr) {
                    *d += xv * gv;
                }
            }
        }
    }
}

/// `dinput[window(i) + tap][..] += Σ_co g[i][co] · wt[tap][co][..]`, the input
/// channels (`NVI` vectors) in registers.
#[inline(always)]
fn input_grad<S: Simd, const NVI: usize>(
    simd: S,
    geo: &Geometry,
    cout: usize,
    wt: &[f32],
    g: &[f32],
    live: &[(usize, usize)],
    dinput: &mut [f32],
) {
    let k = geo.k;
    let (w, _) = S::as_simd_f32s(wt);
    let (d, _) = S::as_mut_simd_f32s(dinput);
    for &(win, at) in live {
        let gr = &g[at..at + cout];
        for ky in 0..k {
            for kx in 0..k {
                let base = (win + ky * geo.row + kx) * NVI;
                let mut acc: [S::f32s; NVI] = std::array::from_fn(|v| d[base + v]);
                let wr = &w[(ky * k + kx) * cout * NVI..][..cout * NVI];
                for (gs, wv) in gr.iter().zip(wr.chunks_exact(NVI)) {
                    let s = simd.splat_f32s(*gs);
                    for v in 0..NVI {
                        acc[v] = simd.mul_add_e_f32s(s, wv[v], acc[v]);
                    }
                }
                d[base..base + NVI].copy_from_slice(&acc);
            }
        }
    }
}

/// [`input_grad`] for any width.
fn input_grad_any(geo: &Geometry, cout: usize, wt: &[f32], g: &[f32], live: &[(usize, usize)], dinput: &mut [f32]) {
    let (k, cin) = (geo.k, geo.cin);
    for &(win, at) in live {
        let gr = &g[at..at + cout];
        for tap in 0..k * k {
            let base = (win + (tap / k) * geo.row + tap % k) * cin;
            let dst = &mut dinput[base..base + cin];
            for (co, gs) in gr.iter().enumerate() {
                for (d, w) in dst.iter_mut().zip(&wt[(tap * cout + co) * cin..][..cin]) {
                    *d += gs * w;
                }
            }
        }
    }
}
