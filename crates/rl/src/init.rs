//! Parameter initialisation: `torch.nn.init.orthogonal_` (SB3's `ortho_init=True`) and
//! PyTorch's default `nn.Linear` initialisation, on the crate's own seeded RNG (candle's cannot
//! be seeded).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// `torch.nn.init.orthogonal_` for a `[rows, cols]` weight (row-major), scaled by `gain`.
///
/// Draws a `rows × cols` standard Gaussian matrix, transposes it if it is wide, takes the Q of
/// its QR decomposition with R's diagonal made positive (modified Gram–Schmidt, applied twice
/// for accuracy), transposes back and multiplies by `gain`. The rows (if `rows <= cols`) or
/// the columns (otherwise) are orthonormal before scaling.
pub fn orthogonal<R: Rng + ?Sized>(rows: usize, cols: usize, gain: f64, rng: &mut R) -> Vec<f32> {
    let g: Vec<f64> = (0..rows * cols)
        .map(|_| StandardNormal.sample(&mut *rng))
        .collect();
    let wide = rows < cols;
    let (m, n) = if wide { (cols, rows) } else { (rows, cols) };
    // Columns of the tall m×n matrix.
    let mut q: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            if wide {
                g[j * cols..(j + 1) * cols].to_vec()
            } else {
                (0..m).map(|i| g[i * cols + j]).collect()
            }
        })
        .collect();
    for j in 0..n {
        for _pass in 0..2 {
            for k in 0..j {
                let (done, rest) = q.split_at_mut(j);
                let dot: f64 = done[k].iter().zip(&rest[0]).map(|(a, b)| a * b).sum();
                for (x, y) in rest[0].iter_mut().zip(&done[k]) {
                    *x -= dot * y;
                }
            }
        }
        let norm = q[j].iter().map(|x| x * x).sum::<f64>().sqrt();
        // A Gaussian matrix is full rank with probability one.
        let norm = if norm > 0.0 { norm } else { 1.0 };
        q[j].iter_mut().for_each(|x| *x /= norm);
    }
    let mut w = vec![0f32; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            let v = if wide { q[i][j] } else { q[j][i] };
            w[i * cols + j] = (v * gain) as f32;
        }
    }
    w
}

/// PyTorch's default `nn.Linear` initialisation of a weight or bias with `n` elements and
/// fan-in `fan_in`: `U(−1/√fan_in, 1/√fan_in)`.
pub(crate) fn torch_default_uniform<R: Rng + ?Sized>(
    n: usize,
    fan_in: usize,
    rng: &mut R,
) -> Vec<f32> {
    let bound = 1.0 / (fan_in.max(1) as f64).sqrt();
    (0..n)
        .map(|_| {
            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            ((u * 2.0 - 1.0) * bound) as f32
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn gram(w: &[f32], rows: usize, cols: usize, by_rows: bool) -> Vec<f64> {
        let n = if by_rows { rows } else { cols };
        let mut g = vec![0.0; n * n];
        for a in 0..n {
            for b in 0..n {
                g[a * n + b] = if by_rows {
                    (0..cols)
                        .map(|j| w[a * cols + j] as f64 * w[b * cols + j] as f64)
                        .sum()
                } else {
                    (0..rows)
                        .map(|i| w[i * cols + a] as f64 * w[i * cols + b] as f64)
                        .sum()
                };
            }
        }
        g
    }

    #[test]
    fn orthogonal_init_is_orthogonal() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for &(rows, cols, gain) in &[
            (128, 5, 1.0),
            (5, 128, 2.0f64),
            (128, 128, 2f64.sqrt()),
            (1, 128, 0.01),
        ] {
            let w = orthogonal(rows, cols, gain, &mut rng);
            let by_rows = rows <= cols;
            let g = gram(&w, rows, cols, by_rows);
            let n = rows.min(cols);
            for a in 0..n {
                for b in 0..n {
                    let expect = if a == b { gain * gain } else { 0.0 };
                    assert!(
                        (g[a * n + b] - expect).abs() < 1e-5 * gain * gain.max(1.0) * 10.0,
                        "{rows}x{cols} gram[{a},{b}] = {}",
                        g[a * n + b]
                    );
                }
            }
        }
    }
}
