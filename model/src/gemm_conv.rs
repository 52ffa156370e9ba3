//! A stride-2 convolution with ReLU for inference, as im2col and one matrix product
//! (nalgebra, which multiplies with `matrixmultiply`'s tuned kernels), for the
//! encoder's second and third layers on the CPU. Same result as Burn's `conv2d`
//! up to float rounding (a test checks it); training keeps Burn's.

use nalgebra::DMatrix;

/// `relu(conv2d(input) + bias)` with stride 2 and padding `k / 2`.
///
/// `input` is `[n, c_in, h, w]` row-major, `weight` `[c_out, c_in, k, k]`, `bias`
/// `[c_out]`. Returns `[n, c_out, oh, ow]` row-major with `oh`, `ow`.
#[allow(clippy::too_many_arguments)]
pub fn conv_relu(
    input: &[f32],
    n: usize,
    c_in: usize,
    h: usize,
    w: usize,
    weight: &[f32],
    bias: &[f32],
    c_out: usize,
    k: usize,
) -> (Vec<f32>, usize, usize) {
    let p = k / 2;
    let (oh, ow) = ((h + 2 * p - k) / 2 + 1, (w + 2 * p - k) / 2 + 1);
    let plane = oh * ow;
    let rows = n * plane;
    let ckk = c_in * k * k;
    if input.len() != n * c_in * h * w || weight.len() != c_out * ckk {
        return (Vec::new(), oh, ow);
    }
    // im2col, transposed: (n · oh · ow) × (c_in · k · k), column-major (one column per
    // kernel tap, contiguous over the output positions).
    let mut cols = vec![0.0f32; rows * ckk];
    for ci in 0..c_in {
        for ky in 0..k {
            for kx in 0..k {
                let r = (ci * k + ky) * k + kx;
                let col = &mut cols[r * rows..(r + 1) * rows];
                for f in 0..n {
                    let src = &input[(f * c_in + ci) * h * w..(f * c_in + ci + 1) * h * w];
                    for oy in 0..oh {
                        let Some(iy) = (2 * oy + ky).checked_sub(p).filter(|&y| y < h) else { continue };
                        let row = &src[iy * w..(iy + 1) * w];
                        let dst = &mut col[f * plane + oy * ow..f * plane + (oy + 1) * ow];
                        for (ox, d) in dst.iter_mut().enumerate() {
                            if let Some(ix) = (2 * ox + kx).checked_sub(p).filter(|&x| x < w) {
                                *d = row[ix];
                            }
                        }
                    }
                }
            }
        }
    }
    let a = DMatrix::from_vec(rows, ckk, cols);
    // The weights as (c_in · k · k) × c_out, column-major: exactly their row-major layout.
    let b = DMatrix::from_column_slice(ckk, c_out, weight);
    let prod = a * b; // rows × c_out, column-major: [o][f][pos]
    let data = prod.as_slice();
    let mut out = vec![0.0f32; n * c_out * plane];
    for o in 0..c_out {
        let bo = bias.get(o).copied().unwrap_or(0.0);
        for f in 0..n {
            let src = &data[o * rows + f * plane..o * rows + (f + 1) * plane];
            let dst = &mut out[(f * c_out + o) * plane..(f * c_out + o + 1) * plane];
            for (d, s) in dst.iter_mut().zip(src) {
                *d = (s + bo).max(0.0);
            }
        }
    }
    (out, oh, ow)
}
