//! A fast tanh for candle's CPU backend.
//!
//! candle 0.11 computes `tanh` element by element with `f32::tanh` (libm, not vectorised); for
//! PPO's two 128-wide tanh MLPs on a 1024 minibatch it was the largest single cost of an
//! update. [`FastTanh`] is a `CustomOp1` computing Eigen's rational approximation (degree 13/6,
//! inputs clamped to ±7.905…, where it is exactly ±1 in `f32`), a loop that the compiler
//! vectorises. Its error against `f64` tanh is below 1e-6 (a few ulps). The backward pass is
//! `grad · (1 − y²)` from the forward output `y`, as for candle's own tanh.

use candle_core::{CpuStorage, CustomOp1, DType, Layout, Shape, Tensor};

/// Eigen's `generic_fast_tanh_float` on one value.
#[inline(always)]
pub fn fast_tanh_f32(x: f32) -> f32 {
    // Eigen's coefficients, written in f64 and rounded once to f32.
    const CLAMP: f32 = 7.905_311_107_635_498_05_f64 as f32;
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

fn fast_tanh_slice(src: &[f32], dst: &mut [f32]) {
    for (d, &s) in dst.iter_mut().zip(src) {
        *d = fast_tanh_f32(s);
    }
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
}
