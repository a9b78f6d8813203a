//! Four bonds per AVX2 vector: the pair kinematics (`kinematics.rs`), the elastic branch of
//! the soft bond (`docs/physics.md`, Soft bond) and of the parallel bond (`docs/physics.md`,
//! Parallel bond), and the pair forces of the scatter (`kinematics::RunAcc::apply`), lane by
//! lane the very operations of the scalar code in the same order:
//!
//!   d = max(sqrt(dx dx + dy dy), 1e-12),  n = (dx, dy) (1 / d),  l_i = d a_i,  l_j = d - l_i,
//!   v_t = -dv_x n_y + dv_y n_x,  dus = v_t dt,  theta = th_j - th_i,
//!   soft:     T = kn A un (+ h),  M = kn I theta,  fs -= ks A dus  (secant factor D = 1),
//!   parallel: T = kn A un,        M = kn I theta,  fs -= ks A dus,
//!   F_j = (-T n_x - fs n_y, -T n_y + fs n_x),  tq_j = -l_j fs - M,  tq_i = -l_i fs + M.
//!
//! IEEE add, sub, mul, div and sqrt are correctly rounded in every lane, so with no fused
//! multiply-add (none is enabled here, and Rust never contracts) and no reassociation each lane
//! gives the bits of the scalar kernel. A lane is returned to the scalar kernel (its bit in the
//! returned mask clear) whenever it leaves the elastic branch: a bond not intact, a soft bond
//! at or past its peak, any failure; a whole group of four when a record is missing or an index
//! is out of range. The scalar kernel then redoes that bond from scratch, so the branchy, rare
//! paths exist once, and the other lanes of the group keep their vector results (each bond's
//! law reads and writes its own records only). The forces are scattered by the caller in bond
//! order (`RunAcc::add`), as in the scalar kernel.
//!
//! The bond records are read in place (`BondCore` 4 words, `BondExt` 13 words apart, both
//! `repr(C)`), two neighbouring fields at a time by 16-byte loads and a transpose; the particle
//! arrays are gathered at the bonds' i and j.

use std::arch::x86_64::*;
use std::mem::{offset_of, size_of};

use super::kinematics::Split;
use crate::engine::bond::soft_bond::SoftLaw;
use crate::engine::bond::{BondCore, BondExt};

/// The four lanes' results: the forces of the scatter and the bond's new incremental shear
/// force, valid in the lanes whose bit is set in `done`.
#[derive(Default)]
pub(super) struct Lanes {
    /// Force on j, N; torque on j and on i, N mm.
    pub fxj: [f64; 4],
    pub fyj: [f64; 4],
    pub tqj: [f64; 4],
    pub tqi: [f64; 4],
    pub fs: [f64; 4],
    /// Lane l is done when bit l is set; the scalar kernel takes the others.
    pub done: u32,
}

/// Word offsets of the fields read from a bond's records.
const CORE_WORDS: usize = size_of::<BondCore>() / 8;
const EXT_WORDS: usize = size_of::<BondExt>() / 8;
const D0: usize = offset_of!(BondCore, d0) / 8;
const KN_A: usize = offset_of!(BondCore, kn_a) / 8;
const KS_A: usize = offset_of!(BondExt, ks_a) / 8;
const KN_I: usize = offset_of!(BondExt, kn_i) / 8;
const INV_AREA: usize = offset_of!(BondExt, inv_area) / 8;
const RBAR_OVER_I: usize = offset_of!(BondExt, rbar_over_i) / 8;
const RBAR: usize = offset_of!(BondExt, rbar) / 8;
const TEN: usize = offset_of!(BondExt, ten) / 8;
const COH: usize = offset_of!(BondExt, coh) / 8;
const TAN_PHI: usize = offset_of!(BondExt, tan_phi) / 8;
const FS: usize = offset_of!(BondExt, fs) / 8;
const PAR_T: usize = offset_of!(BondExt, parallel_tension) / 8;
const ARM_I: usize = offset_of!(BondExt, arm_i) / 8;
// the records are whole words, and the fields loaded in pairs are neighbours (`repr(C)`)
const _: () =
    assert!(size_of::<BondCore>().is_multiple_of(8) && size_of::<BondExt>().is_multiple_of(8));
const _: () = assert!(KN_A == D0 + 1 && KN_I == KS_A + 1 && RBAR_OVER_I == INV_AREA + 1);
const _: () = assert!(TEN == RBAR + 1 && COH == TEN + 1 && TAN_PHI == COH + 1 && FS == TAN_PHI + 1);
const _: () = assert!(ARM_I == PAR_T + 1 && ARM_I + 1 == EXT_WORDS);

/// Four bond records: their particle indices and base pointers for the field gathers.
struct Block {
    i: __m128i,
    j: __m128i,
    core: *const f64,
    ext: *const f64,
}

impl Block {
    /// The four bonds `core[..4]`, `ext[..4]`, or None if a slice is short or an index is out of
    /// the particle arrays (the scalar kernel then reports it).
    #[inline(always)]
    fn new(core: &[BondCore], ext: &[BondExt], n: usize) -> Option<Block> {
        let (c, _) = (core.get(..4)?, ext.get(..4)?);
        let mut ij = [0i32; 8];
        let mut inside = n <= i32::MAX as usize;
        for (l, b) in c.iter().enumerate() {
            // one branch for the four (the indices are nearly always in range)
            inside &= (b.i as usize) < n && (b.j as usize) < n;
            (ij[l], ij[4 + l]) = (b.i as i32, b.j as i32);
        }
        if !inside {
            return None;
        }
        // SAFETY: plain loads of two 16-byte halves of a local array
        let (i, j) = unsafe {
            (
                _mm_loadu_si128(ij.as_ptr() as *const __m128i),
                _mm_loadu_si128(ij.as_ptr().add(4) as *const __m128i),
            )
        };
        Some(Block {
            i,
            j,
            core: core.as_ptr() as *const f64,
            ext: ext.as_ptr() as *const f64,
        })
    }

    /// Fields at words w and w + 1 of the four `BondCore` records.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn core2(&self, w: usize) -> (__m256d, __m256d) {
        assert!(w + 1 < CORE_WORDS);
        // SAFETY: `new` checked that four records exist; w + 1 is within a record
        unsafe { pair(self.core, CORE_WORDS, w) }
    }

    /// Fields at words w and w + 1 of the four `BondExt` records.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn ext2(&self, w: usize) -> (__m256d, __m256d) {
        assert!(w + 1 < EXT_WORDS);
        // SAFETY: as `core2`
        unsafe { pair(self.ext, EXT_WORDS, w) }
    }
}

/// Fields at words w and w + 1 of the four records of `stride` words at `base`: four 16-byte
/// loads and one 4 x 2 transpose (cheaper than two gathers).
///
/// SAFETY: four records of `stride` words at `base`, w + 1 < stride.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn pair(base: *const f64, stride: usize, w: usize) -> (__m256d, __m256d) {
    // SAFETY: the caller's contract
    let (r0, r1, r2, r3) = unsafe {
        (
            _mm_loadu_pd(base.add(w)),
            _mm_loadu_pd(base.add(stride + w)),
            _mm_loadu_pd(base.add(2 * stride + w)),
            _mm_loadu_pd(base.add(3 * stride + w)),
        )
    };
    // [r0 w, r0 w+1, r2 w, r2 w+1] and [r1 w, r1 w+1, r3 w, r3 w+1]
    let a = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(r0), r2);
    let b = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(r1), r3);
    (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
}

/// `a[idx]` for four indices checked against `a.len()` by `Block::new`.
#[target_feature(enable = "avx2")]
#[inline]
fn at(a: &[f64], idx: __m128i) -> __m256d {
    // SAFETY: every index is below the common length of the `Split` arrays (`Block::new`)
    unsafe { _mm256_i32gather_pd::<8>(a.as_ptr(), idx) }
}

#[target_feature(enable = "avx2")]
#[inline]
fn abs(a: __m256d) -> __m256d {
    _mm256_andnot_pd(_mm256_set1_pd(-0.0), a)
}

/// Lane-wise geometry of `kinematics::pair_kin_at` after `Centre::of`.
struct Geo {
    nx: __m256d,
    ny: __m256d,
    d: __m256d,
    li: __m256d,
    lj: __m256d,
    dus: __m256d,
    theta: __m256d,
}

#[target_feature(enable = "avx2")]
#[inline]
fn geometry(s: &Split, b: &Block, arm_i: __m256d, dt: f64) -> Geo {
    let (i, j) = (b.i, b.j);
    let dx = _mm256_sub_pd(at(s.x, j), at(s.x, i));
    let dy = _mm256_sub_pd(at(s.y, j), at(s.y, i));
    let d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
    // f64::max(d, 1e-12) gives 1e-12 for a NaN d, as maxpd with the constant second
    let d = _mm256_max_pd(_mm256_sqrt_pd(d2), _mm256_set1_pd(1e-12));
    let inv_d = _mm256_div_pd(_mm256_set1_pd(1.0), d);
    let (nx, ny) = (_mm256_mul_pd(dx, inv_d), _mm256_mul_pd(dy, inv_d));
    let li = _mm256_mul_pd(d, arm_i);
    let lj = _mm256_sub_pd(d, li);
    let (wi, wj) = (at(s.w, i), at(s.w, j));
    let (wli, wlj) = (_mm256_mul_pd(wi, li), _mm256_mul_pd(wj, lj));
    let dvx = _mm256_sub_pd(
        _mm256_add_pd(at(s.vx, j), _mm256_mul_pd(wlj, ny)),
        _mm256_sub_pd(at(s.vx, i), _mm256_mul_pd(wli, ny)),
    );
    let dvy = _mm256_sub_pd(
        _mm256_sub_pd(at(s.vy, j), _mm256_mul_pd(wlj, nx)),
        _mm256_add_pd(at(s.vy, i), _mm256_mul_pd(wli, nx)),
    );
    let neg_dvx = _mm256_xor_pd(dvx, _mm256_set1_pd(-0.0));
    let vt = _mm256_add_pd(_mm256_mul_pd(neg_dvx, ny), _mm256_mul_pd(dvy, nx));
    Geo {
        nx,
        ny,
        d,
        li,
        lj,
        dus: _mm256_mul_pd(vt, _mm256_set1_pd(dt)),
        theta: _mm256_sub_pd(at(s.th, j), at(s.th, i)),
    }
}

/// Lanes of a group whose bond is intact (`bond::INTACT` = 0), as a mask of four bits; none for
/// a short group.
#[inline(always)]
fn intact(state: &[u8]) -> u32 {
    match state.first_chunk::<4>() {
        // nearly always: all four intact, one 32-bit test
        Some(s) if u32::from_ne_bytes(*s) == 0 => 0xF,
        Some(s) => s
            .iter()
            .enumerate()
            .fold(0, |m, (l, &st)| m | (u32::from(st == 0) << l)),
        None => 0,
    }
}

/// Store the pair forces of the lanes in the elastic branch (`RunAcc::apply`'s operations) and
/// return them as the mask `out.done`: the intact lanes that did not `exit`.
#[target_feature(enable = "avx2")]
#[inline]
#[allow(clippy::too_many_arguments)]
fn finish(
    out: &mut Lanes,
    intact: u32,
    exit: __m256d,
    g: &Geo,
    t: __m256d,
    fs: __m256d,
    m: __m256d,
) -> u32 {
    let done = intact & !(_mm256_movemask_pd(exit) as u32) & 0xF;
    out.done = done;
    if done == 0 {
        return 0;
    }
    let neg = |a| _mm256_xor_pd(a, _mm256_set1_pd(-0.0));
    let nt = neg(t);
    let fxj = _mm256_sub_pd(_mm256_mul_pd(nt, g.nx), _mm256_mul_pd(fs, g.ny));
    let fyj = _mm256_add_pd(_mm256_mul_pd(nt, g.ny), _mm256_mul_pd(fs, g.nx));
    let tqj = _mm256_sub_pd(_mm256_mul_pd(neg(g.lj), fs), m);
    let tqi = _mm256_add_pd(_mm256_mul_pd(neg(g.li), fs), m);
    // SAFETY: each store writes the 4 f64 of one `[f64; 4]`
    unsafe {
        _mm256_storeu_pd(out.fxj.as_mut_ptr(), fxj);
        _mm256_storeu_pd(out.fyj.as_mut_ptr(), fyj);
        _mm256_storeu_pd(out.tqj.as_mut_ptr(), tqj);
        _mm256_storeu_pd(out.tqi.as_mut_ptr(), tqi);
        _mm256_storeu_pd(out.fs.as_mut_ptr(), fs);
    }
    done
}

/// The soft bonds `core[..4]` (states `state[..4]`) in their elastic branch
/// (`soft_bond::update` with D = 1): the mask of the lanes done, with their results in `out`;
/// the other lanes need the scalar kernel. Nothing of the bonds is changed: the caller stores
/// the new shear forces.
#[target_feature(enable = "avx2")]
pub(super) fn soft4(
    s: &Split,
    core: &[BondCore],
    ext: &[BondExt],
    state: &[u8],
    dt: f64,
    law: &SoftLaw,
    out: &mut Lanes,
) -> u32 {
    out.done = 0;
    let intact = intact(state);
    if intact == 0 {
        return 0;
    }
    let Some(b) = Block::new(core, ext, s.x.len()) else {
        return 0;
    };
    let (par_t, arm_i) = b.ext2(PAR_T);
    let g = geometry(s, &b, arm_i, dt);
    let (d0, kn_a) = b.core2(D0);
    let (ks_a, kn_i) = b.ext2(KS_A);
    let (_, inv_area) = b.ext2(INV_AREA - 1);
    let (rbar, ten) = b.ext2(RBAR);
    let (coh, tan_phi) = b.ext2(COH);
    let (fs0, _) = b.ext2(FS);
    let un = _mm256_sub_pd(g.d, d0);
    let kn = _mm256_mul_pd(kn_a, inv_area);
    let mut t = _mm256_mul_pd(kn_a, un);
    let mut u = un;
    if law.parallel_tension {
        t = _mm256_add_pd(t, par_t);
        u = _mm256_add_pd(u, _mm256_div_pd(par_t, kn_a));
    }
    let bend = _mm256_mul_pd(_mm256_set1_pd(law.mcf), rbar);
    u = _mm256_add_pd(u, _mm256_mul_pd(bend, abs(g.theta)));
    // at or past the peak: the softening branch is scalar
    let peak = _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_mul_pd(kn, u), ten);
    let m = _mm256_mul_pd(kn_i, g.theta);
    let fs = _mm256_sub_pd(fs0, _mm256_mul_pd(ks_a, g.dus));
    let tau = _mm256_mul_pd(abs(fs), inv_area);
    // f64::min(x, ten) gives ten for a NaN x, as minpd with ten second
    let sig = _mm256_min_pd(_mm256_mul_pd(t, inv_area), ten);
    let tau_c = _mm256_sub_pd(coh, _mm256_mul_pd(sig, tan_phi));
    let shear = _mm256_cmp_pd::<_CMP_GE_OQ>(tau, tau_c);
    finish(out, intact, _mm256_or_pd(peak, shear), &g, t, fs, m)
}

/// The parallel bonds `core[..4]` (states `state[..4]`, `parallel_bond::update`): the mask of
/// the intact lanes that hold, with their results in `out`; the scalar kernel breaks the
/// failing ones.
#[target_feature(enable = "avx2")]
pub(super) fn parallel4(
    s: &Split,
    core: &[BondCore],
    ext: &[BondExt],
    state: &[u8],
    dt: f64,
    mcf: f64,
    out: &mut Lanes,
) -> u32 {
    out.done = 0;
    let intact = intact(state);
    if intact == 0 {
        return 0;
    }
    let Some(b) = Block::new(core, ext, s.x.len()) else {
        return 0;
    };
    let (_, arm_i) = b.ext2(PAR_T);
    let g = geometry(s, &b, arm_i, dt);
    let (d0, kn_a) = b.core2(D0);
    let (ks_a, kn_i) = b.ext2(KS_A);
    let (inv_area, rbar_over_i) = b.ext2(INV_AREA);
    let (ten, coh) = b.ext2(TEN);
    let (tan_phi, fs0) = b.ext2(TAN_PHI);
    let un = _mm256_sub_pd(g.d, d0);
    let t = _mm256_mul_pd(kn_a, un);
    let fs = _mm256_sub_pd(fs0, _mm256_mul_pd(ks_a, g.dus));
    let m = _mm256_mul_pd(kn_i, g.theta);
    let sigma_avg = _mm256_mul_pd(t, inv_area);
    let peri = _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(mcf), abs(m)), rbar_over_i);
    let sigma = _mm256_add_pd(sigma_avg, peri);
    let tau = _mm256_mul_pd(abs(fs), inv_area);
    let sig = _mm256_min_pd(sigma_avg, ten);
    let tau_c = _mm256_sub_pd(coh, _mm256_mul_pd(sig, tan_phi));
    let exit = _mm256_or_pd(
        _mm256_cmp_pd::<_CMP_GE_OQ>(sigma, ten),
        _mm256_cmp_pd::<_CMP_GE_OQ>(tau, tau_c),
    );
    finish(out, intact, exit, &g, t, fs, m)
}
