//! The CPU kernels the encoder's inference path and its training share: the
//! instruction-set switch, convolutions packed channels-last, the direct stride-2
//! convolution, and the average pooling over regions with its gradient (see
//! [`crate::CpuCnnLstm`] for how they are used).
//!
//! Every kernel is generic over a [`pulp::Simd`] and runs inside [`Isa::run`]; the
//! tests of both crates run each of them on every instruction set the machine has.

use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2d;
use pulp::{Arch, Simd, WithSimd};

/// Output widths of the SIMD layers are padded to a multiple of this, which every
/// SIMD width divides (zero weights and bias in the padding).
pub const LANE_PAD: usize = 16;

/// A stride-2 convolution packed channels-last: `w[ky][kx][ci][co]`.
#[derive(Debug, Clone)]
pub struct PackedConv {
    /// Kernel side (the padding is `k / 2` on every side).
    pub k: usize,
    /// Input channels as stored (the previous layer's padded width).
    pub cin: usize,
    /// Real output channels.
    pub cout: usize,
    /// Output channels as computed and stored.
    pub cout_pad: usize,
    /// The weights, `w[ky][kx][ci][co]` with `ci < cin` and `co < cout_pad`.
    pub w: Vec<f32>,
    /// The bias, `cout_pad` long (zero in the padding).
    pub b: Vec<f32>,
}

/// Which instruction set runs the kernels: the best the CPU has (always, outside
/// tests), or a fixed one so that tests cover every code path on any machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// pulp's run-time choice: AVX-512, AVX2/FMA, NEON or scalar.
    Best,
    /// One lane (the generic kernels).
    Scalar,
    /// Four emulated lanes (NEON's width).
    Scalar128,
    /// AVX2/FMA, if the CPU has it (otherwise as [`Isa::Best`]).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    Avx2,
}

impl Isa {
    /// Every instruction set this machine can run, the emulated ones included (what
    /// the tests run each kernel on).
    pub fn available() -> Vec<Isa> {
        let mut v = vec![Isa::Best, Isa::Scalar, Isa::Scalar128];
        #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
        if pulp::x86::V3::try_new().is_some() {
            v.push(Isa::Avx2);
        }
        v
    }

    /// `f32` lanes of this instruction set's vectors.
    pub fn lanes(self) -> usize {
        struct Lanes;
        impl WithSimd for Lanes {
            type Output = usize;
            #[inline(always)]
            fn with_simd<S: Simd>(self, _: S) -> usize {
                S::F32_LANES
            }
        }
        self.run(Lanes)
    }

    /// Runs `op` with this instruction set.
    #[inline]
    pub fn run<Op: WithSimd>(self, op: Op) -> Op::Output {
        match self {
            Isa::Best => Arch::new().dispatch(op),
            Isa::Scalar => Simd::vectorize(pulp::Scalar, op),
            Isa::Scalar128 => Simd::vectorize(pulp::Scalar128b, op),
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            Isa::Avx2 => match pulp::x86::V3::try_new() {
                Some(v3) => Simd::vectorize(v3, op),
                None => Arch::new().dispatch(op),
            },
        }
    }
}

/// Packs a convolution if it is one this path computes: square kernel, stride 2,
/// no dilation or groups, zero padding `k / 2` on every side.
///
/// `cin_real` is the layer's input channels, `cin_stored` how many the previous
/// layer stores (its padded width); with `pad_out` the output channels are padded to
/// [`LANE_PAD`].
pub fn pack_conv(conv: &Conv2d, cin_real: usize, cin_stored: usize, pad_out: bool) -> Option<PackedConv> {
    let [cout, cin, kh, kw] = conv.weight.val().dims();
    let k = kh;
    let p = k / 2;
    let padding_ok = matches!(conv.padding, PaddingConfig2d::Explicit(a, b, c, d) if [a, b, c, d] == [p; 4]);
    if kw != k
        || conv.stride != [2, 2]
        || conv.dilation != [1, 1]
        || conv.groups != 1
        || !padding_ok
        || cin != cin_real
        || cout == 0
    {
        return None;
    }
    let raw = crate::cpu::host(conv.weight.val().reshape([cout * cin * k * k]))?;
    let bias = match &conv.bias {
        Some(b) => crate::cpu::host(b.val()).filter(|b| b.len() == cout)?,
        None => vec![0.0; cout],
    };
    let cout_pad = if pad_out { cout.div_ceil(LANE_PAD) * LANE_PAD } else { cout };
    let mut w = vec![0.0f32; k * k * cin_stored * cout_pad];
    for co in 0..cout {
        for ci in 0..cin {
            for ky in 0..k {
                for kx in 0..k {
                    w[((ky * k + kx) * cin_stored + ci) * cout_pad + co] = raw[((co * cin + ci) * k + ky) * k + kx];
                }
            }
        }
    }
    let mut b = vec![0.0f32; cout_pad];
    b[..cout].copy_from_slice(&bias);
    Some(PackedConv { k, cin: cin_stored, cout, cout_pad, w, b })
}

/// `dst += src`, element-wise.
#[inline(always)]
pub fn add_into<S: Simd>(simd: S, dst: &mut [f32], src: &[f32]) {
    if dst.len() < S::F32_LANES {
        // Fewer channels than lanes (8 on AVX-512): one masked load and store.
        let v = simd.add_f32s(simd.partial_load_f32s(dst), simd.partial_load_f32s(src));
        simd.partial_store_f32s(dst, v);
        return;
    }
    let (dv, dt) = S::as_mut_simd_f32s(dst);
    let (sv, st) = S::as_simd_f32s(src);
    for (d, s) in dv.iter_mut().zip(sv) {
        *d = simd.add_f32s(*d, *s);
    }
    for (d, s) in dt.iter_mut().zip(st) {
        *d += s;
    }
}

/// Runs a stride-2 convolution over a padded channels-last `input` whose rows hold
/// `row` cells, and stores the ReLU of each of the `side × side` outputs (all
/// channels) at vector `(oy · row_out + ox) · nv` of `dst` — at the output positions
/// `at` only (row-major `oy · side + ox`), or every position with `None`; the other outputs of `dst` are left as they are
/// (on instruction sets without a specialised block, every position is computed).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn conv_layer_at<S: Simd>(
    simd: S,
    layer: &PackedConv,
    input: &[f32],
    row: usize,
    side: usize,
    dst: &mut [S::f32s],
    row_out: usize,
    at: Option<&[usize]>,
) {
    let (w, _) = S::as_simd_f32s(&layer.w);
    let (b, _) = S::as_simd_f32s(&layer.b);
    let g = Geometry { row, side, cin: layer.cin, k: layer.k, row_out };
    match layer.cout_pad / S::F32_LANES {
        1 => conv_rows::<S, 1, 8>(simd, &g, input, w, b, dst, at),
        2 => conv_rows::<S, 2, 5>(simd, &g, input, w, b, dst, at),
        4 => conv_rows::<S, 4, 2>(simd, &g, input, w, b, dst, at),
        8 => conv_rows::<S, 8, 1>(simd, &g, input, w, b, dst, at),
        nv => conv_any(simd, &g, input, w, b, nv, dst),
    }
}

/// Sizes of one convolution's input and output.
#[derive(Debug, Clone, Copy)]
pub struct Geometry {
    /// Cells per padded input row.
    pub row: usize,
    /// Output side.
    pub side: usize,
    /// Input channels (as stored).
    pub cin: usize,
    /// Kernel side.
    pub k: usize,
    /// Cells per output row in the destination.
    pub row_out: usize,
}

impl Geometry {
    /// Input cell (padded grid) where output position `i`'s window starts.
    #[inline(always)]
    pub fn window(&self, i: usize) -> usize {
        2 * (i / self.side) * self.row + 2 * (i % self.side)
    }
}

/// [`conv_layer_at`] with `NV` output vectors per position and `P` positions per block;
/// the positions run row-major over the whole output, so a block may wrap to the
/// next row and only the last one can be short.
#[inline(always)]
fn conv_rows<S: Simd, const NV: usize, const P: usize>(
    simd: S,
    g: &Geometry,
    input: &[f32],
    w: &[S::f32s],
    b: &[S::f32s],
    dst: &mut [S::f32s],
    list: Option<&[usize]>,
) {
    let bias: [S::f32s; NV] = std::array::from_fn(|v| b[v]);
    let total = list.map_or(g.side * g.side, <[usize]>::len);
    let pos = |n: usize| list.map_or(n, |l| l[n]);
    // Input offset (cells) of the n-th output position's window, and where it is stored.
    let src = |n: usize| g.window(pos(n));
    let at = |n: usize| {
        let i = pos(n);
        ((i / g.side) * g.row_out + i % g.side) * NV
    };
    let mut i = 0;
    while i < total {
        if i + P <= total {
            let acc = conv_block::<S, NV, P>(simd, g, input, w, bias, std::array::from_fn(|j| src(i + j)));
            for (j, a) in acc.iter().enumerate() {
                store_relu(simd, &mut dst[at(i + j)..], a);
            }
            i += P;
        } else {
            let [a] = conv_block::<S, NV, 1>(simd, g, input, w, bias, [src(i)]);
            store_relu(simd, &mut dst[at(i)..], &a);
            i += 1;
        }
    }
}

/// The ReLU of one output's `NV` channel vectors, at the start of `dst`.
#[inline(always)]
fn store_relu<S: Simd, const NV: usize>(simd: S, dst: &mut [S::f32s], acc: &[S::f32s; NV]) {
    let zero = simd.splat_f32s(0.0);
    for (d, v) in dst[..NV].iter_mut().zip(acc) {
        *d = simd.max_f32s(*v, zero);
    }
}

/// `P` outputs whose windows start at input cells `base`: every output channel in
/// `NV` registers, one broadcast input value times one weight vector per multiply-add.
#[inline(always)]
fn conv_block<S: Simd, const NV: usize, const P: usize>(
    simd: S,
    g: &Geometry,
    input: &[f32],
    w: &[S::f32s],
    bias: [S::f32s; NV],
    base: [usize; P],
) -> [[S::f32s; NV]; P] {
    let (k, cin) = (g.k, g.cin);
    let mut acc = [bias; P];
    for ky in 0..k {
        for kx in 0..k {
            let wt = &w[(ky * k + kx) * cin * NV..][..cin * NV];
            let tap = ky * g.row + kx;
            let mut xs: [&[f32]; P] = [&[]; P];
            for (x, b) in xs.iter_mut().zip(base) {
                let at = (b + tap) * cin;
                *x = &input[at..at + cin];
            }
            for (ci, wv) in wt.chunks_exact(NV).enumerate() {
                for j in 0..P {
                    let x = simd.splat_f32s(xs[j][ci]);
                    for v in 0..NV {
                        acc[j][v] = simd.mul_add_e_f32s(x, wv[v], acc[j][v]);
                    }
                }
            }
        }
    }
    acc
}

/// [`conv_layer_at`] for any number of output vectors (narrow SIMD or scalar).
#[inline(always)]
fn conv_any<S: Simd>(simd: S, g: &Geometry, input: &[f32], w: &[S::f32s], b: &[S::f32s], nv: usize, dst: &mut [S::f32s]) {
    let (k, cin) = (g.k, g.cin);
    let zero = simd.splat_f32s(0.0);
    for oy in 0..g.side {
        for ox in 0..g.side {
            let at = (oy * g.row_out + ox) * nv;
            let acc = &mut dst[at..at + nv];
            acc.copy_from_slice(&b[..nv]);
            for ky in 0..k {
                for kx in 0..k {
                    let src = ((2 * oy + ky) * g.row + 2 * ox + kx) * cin;
                    for (ci, &xv) in input[src..src + cin].iter().enumerate() {
                        let x = simd.splat_f32s(xv);
                        let wv = &w[((ky * k + kx) * cin + ci) * nv..][..nv];
                        for (a, wq) in acc.iter_mut().zip(wv) {
                            *a = simd.mul_add_e_f32s(x, *wq, *a);
                        }
                    }
                }
            }
            for a in acc.iter_mut() {
                *a = simd.max_f32s(*a, zero);
            }
        }
    }
}

/// The output side of a stride-2 convolution with kernel `k` (padding `k / 2`) over
/// `n` cells; `None` when the kernel does not fit or the side overflows.
pub fn conv_side(n: usize, k: usize) -> Option<usize> {
    n.checked_add(2 * (k / 2))?.checked_sub(k).map(|v| v / 2 + 1)
}

/// Band `i` of `pool` equal-as-can-be bands over `side` cells (rows or columns): the
/// cells `i·side/pool .. (i+1)·side/pool`, so the bands tile the side without overlap
/// (each is non-empty when `pool ≤ side`).
pub fn pool_band(i: usize, side: usize, pool: usize) -> std::ops::Range<usize> {
    i * side / pool..(i + 1) * side / pool
}

/// Average-pools a channels-last `side × side` activation (`stride` values per cell,
/// the first `cout` of them channels) into `pool × pool` regions of
/// [`pool_band`]s, region-major: `out[(ry · pool + rx) · cout + c]` (`pool` 1 is global
/// average pooling). Each region's cells are summed in row-major order with
/// [`add_into`] (the channels in SIMD lanes: it runs on every frame a prediction tick
/// encodes), then scaled.
#[inline(always)]
pub fn pool_into<S: Simd>(simd: S, act: &[f32], side: usize, stride: usize, cout: usize, pool: usize, out: &mut [f32]) {
    for (region, o) in out.chunks_exact_mut(cout).enumerate().take(pool * pool) {
        let (rows, cols) = (pool_band(region / pool, side, pool), pool_band(region % pool, side, pool));
        let scale = 1.0 / (rows.len() * cols.len()).max(1) as f32;
        o.fill(0.0);
        for y in rows {
            for px in act[(y * side + cols.start) * stride..(y * side + cols.end) * stride].chunks_exact(stride) {
                add_into(simd, o, &px[..cout]);
            }
        }
        o.iter_mut().for_each(|v| *v *= scale);
    }
}

/// The gradient of [`pool_into`] with respect to each cell of the ReLU's output `act`,
/// through the ReLU: `g[cell][c] = grad[region][c] / area` where `act > 0`, else 0
/// (`g` laid out as `act`; its padding channels are left as they are).
pub fn pool_backward(act: &[f32], grad: &[f32], side: usize, stride: usize, cout: usize, pool: usize, g: &mut [f32]) {
    for (region, up) in grad.chunks_exact(cout).enumerate().take(pool * pool) {
        let (rows, cols) = (pool_band(region / pool, side, pool), pool_band(region % pool, side, pool));
        let scale = 1.0 / (rows.len() * cols.len()).max(1) as f32;
        for y in rows {
            let span = (y * side + cols.start) * stride..(y * side + cols.end) * stride;
            for (g, a) in g[span.clone()].chunks_exact_mut(stride).zip(act[span].chunks_exact(stride)) {
                for ((g, a), up) in g.iter_mut().zip(a).zip(up) {
                    *g = if *a > 0.0 { up * scale } else { 0.0 };
                }
            }
        }
    }
}
