//! CPU dispatch: each step runs [`Engine::advance`] compiled for x86-64-v3 when the CPU has it.

use greentime_simulator::StepStats;

use crate::engine::Engine;

/// Whether the CPU has the features of x86-64-v3 that [`Engine::advance_fastest`] uses.
pub(crate) fn has_x86_64_v3() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        has!("avx")
            && has!("avx2")
            && has!("fma")
            && has!("bmi1")
            && has!("bmi2")
            && has!("lzcnt")
            && has!("movbe")
            && has!("f16c")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

impl Engine {
    /// [`Engine::advance`] compiled for x86-64-v3 (AVX2, FMA, BMI) when the CPU has it, which
    /// takes fewer instructions (three-operand forms; Rust never fuses a multiply and an add
    /// on its own, so the results are the same bits either way), and as built otherwise.
    pub(crate) fn advance_fastest(&mut self) -> StepStats {
        #[cfg(target_arch = "x86_64")]
        {
            /// # Safety
            /// The CPU must have every feature enabled here.
            #[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c")]
            unsafe fn advance_v3(engine: &mut Engine) -> StepStats {
                engine.advance_as::<false>()
            }
            /// [`advance_v3`] for an engine whose links yield (a function of its own, so that
            /// the yielding code leaves the other step's code as it was).
            ///
            /// # Safety
            /// The CPU must have every feature enabled here.
            #[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c")]
            unsafe fn advance_yielding_v3(engine: &mut Engine) -> StepStats {
                engine.advance_as::<true>()
            }
            if self.x86_64_v3 {
                // SAFETY: Engine::new checked that the CPU has these features.
                return unsafe {
                    if self.yielding {
                        advance_yielding_v3(self)
                    } else {
                        advance_v3(self)
                    }
                };
            }
        }
        self.advance()
    }

    /// Whether steps run the code compiled for x86-64-v3 (AVX2, FMA, BMI), which takes fewer
    /// instructions (docs/engine.md, "Speed"): when the CPU has it, unless [`Engine::use_portable_code`] was called.
    pub fn uses_x86_64_v3(&self) -> bool {
        self.x86_64_v3
    }

    /// Runs the steps on the code as built, whatever the CPU has (for comparing the two).
    pub fn use_portable_code(&mut self) {
        self.x86_64_v3 = false;
    }
}
