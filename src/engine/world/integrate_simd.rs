//! Four free particles per AVX2 vector: the damped leapfrog of `integrate.rs` (`docs/physics.md`,
//! Time step and integration, and Local damping),
//!
//!   v += F (1 - alpha sign(F (v - v_ref))) / m dt,   x += v dt,   (the same for y and rotation)
//!
//! lane by lane the operations of `Advance::one` in the same order (no fused multiply-add, no
//! reassociation), so the same bits; then the forces are cleared and the Verlet stray test
//! |x - x_ref - v_drift tau|^2 > (skin / 2)^2 is taken over the four.

use std::arch::x86_64::*;

use super::integrate::Advance;

/// Cundall damping of four degrees of freedom, `integrate::damped` lane by lane: the sign of
/// F v is +1, -1 or +0 exactly as the scalar `i32` difference gives it.
#[target_feature(enable = "avx2")]
#[inline]
fn damped(f: __m256d, v: __m256d, alpha: __m256d) -> __m256d {
    let s = _mm256_mul_pd(f, v);
    let (zero, one) = (_mm256_setzero_pd(), _mm256_set1_pd(1.0));
    let pos = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(s, zero), one);
    let neg = _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(s, zero), one);
    let sign = _mm256_sub_pd(pos, neg);
    _mm256_mul_pd(f, _mm256_sub_pd(one, _mm256_mul_pd(alpha, sign)))
}

/// Load four values of `a` from index k, unchecked: one check per step covers every array and
/// group (`Advance::all_avx2`), where a check per load cost about a third of this kernel.
///
/// SAFETY: k + 4 <= a.len().
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn ld(a: &[f64], k: usize) -> __m256d {
    debug_assert!(k + 4 <= a.len());
    // SAFETY: the caller's contract
    unsafe { _mm256_loadu_pd(a.as_ptr().add(k)) }
}

/// Store four values into `a` from index k, unchecked (as `ld`).
///
/// SAFETY: k + 4 <= a.len().
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn st(a: &mut [f64], k: usize, v: __m256d) {
    debug_assert!(k + 4 <= a.len());
    // SAFETY: the caller's contract
    unsafe { _mm256_storeu_pd(a.as_mut_ptr().add(k), v) }
}

/// Advance the four free (`Kinematics::Dynamic`) particles k..k + 4 and clear their forces;
/// returns whether one strayed more than half the skin. `DAMPED` false is the undamped world
/// (alpha = 0, the strip): F itself instead of F (1 - 0 sign(F v)), which is F bit for bit
/// (0 sign is +-0 or 0, 1 - +-0 is 1, F 1 is F), without the sign test or the reference
/// velocity. Inlined into the caller's loop (`Advance::all_avx2`): a call per group cost more
/// than a third of the integration.
///
/// SAFETY: every array of `a` has at least k + 4 elements.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) unsafe fn four<const DAMPED: bool>(a: &mut Advance, k: usize) -> bool {
    // SAFETY (every `ld` and `st` of the block): the caller's contract
    unsafe {
        let dt = _mm256_set1_pd(a.dt);
        let alpha = _mm256_set1_pd(a.alpha);
        let inv_m = ld(a.inv_m, k);
        let (fx, mut vx) = (ld(a.fx, k), ld(a.vx, k));
        // undamped (the strip): F itself, without reading the reference velocity
        let fxd = if DAMPED {
            damped(fx, _mm256_sub_pd(vx, ld(a.vref, k)), alpha)
        } else {
            fx
        };
        vx = _mm256_add_pd(vx, _mm256_mul_pd(_mm256_mul_pd(fxd, inv_m), dt));
        let vy = ld(a.vy, k);
        let fyd = if DAMPED {
            damped(ld(a.fy, k), vy, alpha)
        } else {
            ld(a.fy, k)
        };
        let vy = _mm256_add_pd(vy, _mm256_mul_pd(_mm256_mul_pd(fyd, inv_m), dt));
        let x = _mm256_add_pd(ld(a.x, k), _mm256_mul_pd(vx, dt));
        let y = _mm256_add_pd(ld(a.y, k), _mm256_mul_pd(vy, dt));
        st(a.vx, k, vx);
        st(a.vy, k, vy);
        st(a.x, k, x);
        st(a.y, k, y);
        let zero = _mm256_setzero_pd();
        if a.torques {
            let w = ld(a.w, k);
            let tqd = if DAMPED {
                damped(ld(a.tq, k), w, alpha)
            } else {
                ld(a.tq, k)
            };
            let w = _mm256_add_pd(w, _mm256_mul_pd(_mm256_mul_pd(tqd, ld(a.inv_i, k)), dt));
            let th = _mm256_add_pd(ld(a.th, k), _mm256_mul_pd(w, dt));
            st(a.w, k, w);
            st(a.th, k, th);
            st(a.tq, k, zero);
        }
        st(a.fx, k, zero);
        st(a.fy, k, zero);
        let drift = _mm256_mul_pd(ld(a.drift, k), _mm256_set1_pd(a.tau));
        let ux = _mm256_sub_pd(_mm256_sub_pd(x, ld(a.x_ref, k)), drift);
        let uy = _mm256_sub_pd(y, ld(a.y_ref, k));
        let u2 = _mm256_add_pd(_mm256_mul_pd(ux, ux), _mm256_mul_pd(uy, uy));
        let far = _mm256_cmp_pd::<_CMP_GT_OQ>(u2, _mm256_set1_pd(a.half_skin2));
        _mm256_movemask_pd(far) != 0
    }
}
