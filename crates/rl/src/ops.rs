//! Fast tanh layers for candle's CPU backend.
//!
//! candle 0.11 computes `tanh` element by element with `f32::tanh` (libm, not vectorised), and
//! its backward pass of a bias `broadcast_add` sums the `[B, H]` gradient over the batch with a
//! generic strided reduction (a division and a modulo per element). For PPO's two 128-wide tanh
//! MLPs on a 1024 minibatch these two were most of an update. This module has:
//!
//! * [`fast_tanh_f32`]: Eigen's rational approximation of tanh (degree 13/6, inputs clamped to
//!   ±7.905…, where it is ±1 in `f32`), a loop the compiler vectorises; error below 1e-6;
//! * [`FastTanh`]: it as a `CustomOp1`, backward `grad · (1 − y²)` from the output `y`, as for
//!   candle's own tanh;
//! * [`BiasTanh`]: the hidden layer's `tanh(z + b)` fused into one `CustomOp2`, whose backward
//!   computes `dz = grad · (1 − y²)` in one pass and the bias gradient as a row-by-row
//!   column sum.
//!
//! [`TanhImpl`] chooses between candle's ops and these (see the crate's `timings` example).

use candle_core::{CpuStorage, CustomOp1, CustomOp2, DType, Layout, Shape, Tensor};
use serde::{Deserialize, Serialize};

/// How hidden layers compute `tanh(x·Wᵀ + b)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TanhImpl {
    /// candle's `broadcast_add` and `tanh` (scalar libm tanh, slow bias gradient).
    Candle,
    /// candle's `broadcast_add`, then [`FastTanh`].
    FastOp,
    /// [`BiasTanh`]: bias add and fast tanh fused, fast bias gradient (the default).
    #[default]
    Fused,
}

/// Eigen's `generic_fast_tanh_float` on one value.
#[inline(always)]
pub fn fast_tanh_f32(x: f32) -> f32 {
    // Eigen's coefficients, written in f64 and rounded once to f32.
    const CLAMP: f32 = 7.905_311_107_635_498_f64 as f32;
    const TINY: f32 = 0.0004;
    const A1: f32 = 4.893_524_558_917_86e-3_f64 as f32;
    const A3: f32 = 6.372_619_288_754_36e-4_f64 as f32;
    const A5: f32 = 1.485_722_357_179_79e-5_f64 as f32;
    const A7: f32 = 5.122_297_090_371_14e-8_f64 as f32;
    const A9: f32 = -8.604_671_522_137_35e-11_f64 as f32;
    const A11: f32 = 2.000_187_904_824_77e-13_f64 as f32;
    const A13: f32 = -2.760_768_477_423_55e-16_f64 as f32;
    const B0: f32 = 4.893_525_185_543_85e-3_f64 as f32;
    const B2: f32 = 2.268_434_632_439_00e-3_f64 as f32;
    const B4: f32 = 1.185_347_056_866_54e-4_f64 as f32;
    const B6: f32 = 1.198_258_394_667_02e-6_f64 as f32;
    let c = x.clamp(-CLAMP, CLAMP);
    let x2 = c * c;
    let mut p = A13;
    p = p * x2 + A11;
    p = p * x2 + A9;
    p = p * x2 + A7;
    p = p * x2 + A5;
    p = p * x2 + A3;
    p = p * x2 + A1;
    p *= c;
    let mut q = B6;
    q = q * x2 + B4;
    q = q * x2 + B2;
    q = q * x2 + B0;
    let r = p / q;
    if x.abs() < TINY { x } else { r }
}

/// Runs `f` compiled with AVX2 enabled when the CPU has it (the loops below are plain IEEE
/// arithmetic in a fixed order, so the results are the same bits either way; only the vector
/// width changes). The closure is inlined into the AVX2 function.
#[inline(always)]
fn vectorised<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        /// # Safety
        /// The CPU must support AVX2.
        #[target_feature(enable = "avx2")]
        unsafe fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { with_avx2(f) };
        }
    }
    f()
}

fn fast_tanh_slice(src: &[f32], dst: &mut [f32]) {
    vectorised(
        #[inline(always)]
        || {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d = fast_tanh_f32(s);
            }
        },
    )
}

/// The fast tanh as a candle op with a backward pass (CPU; `f32` uses the approximation, `f64`
/// uses `f64::tanh`). Apply it with [`tanh`].
#[derive(Debug, Clone, Copy, Default)]
pub struct FastTanh;

impl CustomOp1 for FastTanh {
    fn name(&self) -> &'static str {
        "fast-tanh"
    }

    fn cpu_fwd(
        &self,
        storage: &CpuStorage,
        layout: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let Some((start, end)) = layout.contiguous_offsets() else {
            candle_core::bail!("fast-tanh: input must be contiguous");
        };
        let out = match storage {
            CpuStorage::F32(v) => {
                let src = &v[start..end];
                let mut dst = vec![0f32; src.len()];
                fast_tanh_slice(src, &mut dst);
                CpuStorage::F32(dst)
            }
            CpuStorage::F64(v) => CpuStorage::F64(v[start..end].iter().map(|x| x.tanh()).collect()),
            _ => candle_core::bail!("fast-tanh: only f32 and f64 are supported"),
        };
        Ok((out, layout.shape().clone()))
    }

    fn bwd(
        &self,
        _arg: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        // d tanh(x)/dx = 1 - tanh(x)^2, from the output.
        let one_minus_y2 = res.sqr()?.affine(-1.0, 1.0)?;
        Ok(Some(grad_res.mul(&one_minus_y2)?))
    }
}

/// `tanh(x)`: [`FastTanh`] when `fast` (and the tensor is `f32`/`f64` on the CPU), else
/// candle's own.
pub fn tanh(x: &Tensor, fast: bool) -> candle_core::Result<Tensor> {
    if fast && x.device().is_cpu() && matches!(x.dtype(), DType::F32 | DType::F64) {
        x.contiguous()?.apply_op1(FastTanh)
    } else {
        x.tanh()
    }
}

fn contiguous_f32<'a>(s: &'a CpuStorage, l: &Layout, op: &str) -> candle_core::Result<&'a [f32]> {
    match (s, l.contiguous_offsets()) {
        (CpuStorage::F32(v), Some((a, b))) => Ok(&v[a..b]),
        (CpuStorage::F32(_), None) => candle_core::bail!("{op}: input must be contiguous"),
        _ => candle_core::bail!("{op}: only f32 is supported"),
    }
}

/// `y = tanh(z + b)` for `z: [B, H]` and `b: [H]`, `f32`, CPU; see the module docs.
#[derive(Debug, Clone, Copy, Default)]
pub struct BiasTanh;

impl CustomOp2 for BiasTanh {
    fn name(&self) -> &'static str {
        "bias-tanh"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let z = contiguous_f32(s1, l1, "bias-tanh")?;
        let b = contiguous_f32(s2, l2, "bias-tanh")?;
        let h = b.len();
        if l2.dims().len() != 1 || l1.dims().last() != Some(&h) {
            candle_core::bail!("bias-tanh: shapes {:?} and {:?}", l1.dims(), l2.dims());
        }
        let mut out = vec![0f32; z.len()];
        vectorised(
            #[inline(always)]
            || {
                for (o, zr) in out.chunks_exact_mut(h).zip(z.chunks_exact(h)) {
                    for ((o, &z), &b) in o.iter_mut().zip(zr).zip(b) {
                        *o = fast_tanh_f32(z + b);
                    }
                }
            },
        );
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        _z: &Tensor,
        _b: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let dz = res.apply_op2_no_bwd(&grad_res.contiguous()?, &TanhGrad)?;
        let db = dz.apply_op1_no_bwd(&ColumnSum)?;
        Ok((Some(dz), Some(db)))
    }
}

/// `grad · (1 − y²)` from `(y, grad)`, no backward.
struct TanhGrad;

impl CustomOp2 for TanhGrad {
    fn name(&self) -> &'static str {
        "tanh-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let y = contiguous_f32(s1, l1, "tanh-grad")?;
        let g = contiguous_f32(s2, l2, "tanh-grad")?;
        if y.len() != g.len() {
            candle_core::bail!("tanh-grad: shapes {:?} and {:?}", l1.dims(), l2.dims());
        }
        let out = vectorised(
            #[inline(always)]
            || y.iter().zip(g).map(|(&y, &g)| g * (1.0 - y * y)).collect(),
        );
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

/// Sum of a `[B, H]` tensor over its rows: `[H]`, no backward.
struct ColumnSum;

impl CustomOp1 for ColumnSum {
    fn name(&self) -> &'static str {
        "column-sum"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = contiguous_f32(s, l, "column-sum")?;
        let &[_, h] = l.dims() else {
            candle_core::bail!("column-sum: expected a matrix, got {:?}", l.dims());
        };
        let mut acc = vec![0f32; h];
        for row in x.chunks_exact(h) {
            for (a, &v) in acc.iter_mut().zip(row) {
                *a += v;
            }
        }
        Ok((CpuStorage::F32(acc), Shape::from(h)))
    }
}

/// A hidden layer's activation `tanh(z + b)` (`z = x·Wᵀ`, `[B, H]`; `b: [H]`) computed as
/// `imp` says. Every implementation has a backward pass.
pub fn bias_tanh(z: &Tensor, b: &Tensor, imp: TanhImpl) -> candle_core::Result<Tensor> {
    let cpu_f32 = z.device().is_cpu() && z.dtype() == DType::F32 && z.rank() == 2;
    match imp {
        TanhImpl::Fused if cpu_f32 => z.contiguous()?.apply_op2(&b.contiguous()?, BiasTanh),
        TanhImpl::Fused | TanhImpl::FastOp => tanh(&z.broadcast_add(b)?, true),
        TanhImpl::Candle => z.broadcast_add(b)?.tanh(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn fast_tanh_is_accurate() {
        let mut worst = 0f64;
        let mut x = -12.0f32;
        while x < 12.0 {
            let e = (f64::from(fast_tanh_f32(x)) - f64::from(x).tanh()).abs();
            worst = worst.max(e);
            x += 1e-3;
        }
        assert!(worst < 1e-6, "max error {worst}");
        assert_eq!(fast_tanh_f32(0.0), 0.0);
        assert_eq!(fast_tanh_f32(100.0), 1.0);
        assert_eq!(fast_tanh_f32(-100.0), -1.0);
    }

    #[test]
    fn fast_tanh_gradient_matches_candle() -> candle_core::Result<()> {
        let dev = Device::Cpu;
        let data: Vec<f32> = (0..64).map(|i| (i as f32 - 32.0) * 0.11).collect();
        let v = Var::from_vec(data, (8, 8), &dev)?;
        let w = Tensor::arange(0f32, 64.0, &dev)?.reshape((8, 8))?;
        let g_fast = tanh(v.as_tensor(), true)?.mul(&w)?.sum_all()?.backward()?;
        let g_ref = v.as_tensor().tanh()?.mul(&w)?.sum_all()?.backward()?;
        let a = g_fast
            .get(v.as_tensor())
            .unwrap()
            .flatten_all()?
            .to_vec1::<f32>()?;
        let b = g_ref
            .get(v.as_tensor())
            .unwrap()
            .flatten_all()?
            .to_vec1::<f32>()?;
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-4 * y.abs().max(1.0), "{x} vs {y}");
        }
        Ok(())
    }

    #[test]
    fn fused_bias_tanh_matches_candle() -> candle_core::Result<()> {
        let dev = Device::Cpu;
        let z: Vec<f32> = (0..24).map(|i| ((i * 7 % 11) as f32 - 5.0) * 0.3).collect();
        let z = Var::from_vec(z, (4, 6), &dev)?;
        let b = Var::from_vec(vec![0.1f32, -0.2, 0.3, -0.4, 0.5, 2.0], 6, &dev)?;
        let w = Tensor::arange(0f32, 24.0, &dev)?
            .reshape((4, 6))?
            .affine(0.1, -1.0)?;
        let run = |imp| -> candle_core::Result<(Vec<f32>, Vec<f32>, Vec<f32>)> {
            let y = bias_tanh(z.as_tensor(), b.as_tensor(), imp)?;
            let g = y.mul(&w)?.sum_all()?.backward()?;
            Ok((
                y.flatten_all()?.to_vec1()?,
                g.get(z.as_tensor()).unwrap().flatten_all()?.to_vec1()?,
                g.get(b.as_tensor()).unwrap().to_vec1()?,
            ))
        };
        let reference = run(TanhImpl::Candle)?;
        for imp in [TanhImpl::FastOp, TanhImpl::Fused] {
            let got = run(imp)?;
            for (x, y) in [
                (&got.0, &reference.0),
                (&got.1, &reference.1),
                (&got.2, &reference.2),
            ] {
                for (a, b) in x.iter().zip(y) {
                    assert!(
                        (a - b).abs() < 1e-5 * b.abs().max(1.0),
                        "{imp:?}: {a} vs {b}"
                    );
                }
            }
        }
        Ok(())
    }
}
