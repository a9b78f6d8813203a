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
//! `repr(C)`), two neighbouring fields at a time by 16-byte loads and a transpose. The particles'
//! kinematics are read from their packed rows (`KinRows`: x, y, vx, vy, omega, angle of one
//! particle in one 64-byte line, copied from the particle arrays at the start of the bond
//! forces), in the same way: three 16-byte pairs per particle and a transpose, instead of twelve
//! gathers from six arrays per group of four (AVX2 gathers are slow, on AMD Zen especially, and
//! each touched six cache lines per particle). The copies are the same values, so the same bits.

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

/// One particle's kinematics for the AVX2 bond kernels, one cache line: x, y (mm), vx, vy
/// (mm/s), omega (rad/s), angle (rad), two unused words. The field pairs (x, y), (vx, vy),
/// (omega, angle) are neighbours: the kernels load them two at a time.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(super) struct KinRow([f64; 8]);

/// Word offsets in a `KinRow`.
const KX: usize = 0;
const KVX: usize = 2;
const KW: usize = 4;

/// The packed kinematics of every particle (`KinRow`), refreshed from the particle arrays by
/// `pack` at the start of each step's bond forces: nothing else writes it, and nothing reads it
/// but the AVX2 bond kernels of the same step, so it can never be stale. Kept between steps for
/// its capacity only (no allocation per step).
#[derive(Debug, Clone, Default)]
pub(super) struct KinRows {
    rows: Vec<KinRow>,
}

impl KinRows {
    /// Copy x, y, vx, vy, omega and angle of every particle into its row (four particles at a
    /// time: six 4-wide loads, a 4 x 4 and a 4 x 2 transpose, 32- and 16-byte stores).
    #[target_feature(enable = "avx2")]
    pub(super) fn pack(&mut self, s: &Split) {
        let n = s.x.len();
        if self.rows.len() != n {
            self.rows.resize(n, KinRow::default());
        }
        let (x, y, vx, vy, w, th) = (s.x, s.y, s.vx, s.vy, s.w, &s.th[..n]);
        let (x, y, vx, vy, w) = (&x[..n], &y[..n], &vx[..n], &vy[..n], &w[..n]);
        let rows = &mut self.rows[..n];
        let n4 = n - n % 4;
        let ld = |a: &[f64], k: usize| {
            let a = &a[k..k + 4];
            // SAFETY: four elements
            unsafe { _mm256_loadu_pd(a.as_ptr()) }
        };
        for k in (0..n4).step_by(4) {
            let (a, b, c, d) = (ld(x, k), ld(y, k), ld(vx, k), ld(vy, k));
            // 4 x 4 transpose of (x, y, vx, vy)
            let (ab0, ab1) = (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b));
            let (cd0, cd1) = (_mm256_unpacklo_pd(c, d), _mm256_unpackhi_pd(c, d));
            let r0 = _mm256_permute2f128_pd::<0x20>(ab0, cd0);
            let r1 = _mm256_permute2f128_pd::<0x20>(ab1, cd1);
            let r2 = _mm256_permute2f128_pd::<0x31>(ab0, cd0);
            let r3 = _mm256_permute2f128_pd::<0x31>(ab1, cd1);
            // (omega, angle) pairs: [w0 t0 w2 t2], [w1 t1 w3 t3]
            let (e, f) = (ld(w, k), ld(th, k));
            let (ef0, ef1) = (_mm256_unpacklo_pd(e, f), _mm256_unpackhi_pd(e, f));
            let rs = &mut rows[k..k + 4];
            let base = rs.as_mut_ptr();
            // SAFETY: each store writes within one row of `rs` (8 words; 4 + 2 written), and
            // the rows are 64-byte aligned (`KinRow`), as the aligned 32- and 16-byte stores need
            unsafe {
                let p = |l: usize| base.add(l) as *mut f64;
                _mm256_store_pd(p(0), r0);
                _mm256_store_pd(p(1), r1);
                _mm256_store_pd(p(2), r2);
                _mm256_store_pd(p(3), r3);
                _mm_store_pd(p(0).add(KW), _mm256_castpd256_pd128(ef0));
                _mm_store_pd(p(1).add(KW), _mm256_castpd256_pd128(ef1));
                _mm_store_pd(p(2).add(KW), _mm256_extractf128_pd::<1>(ef0));
                _mm_store_pd(p(3).add(KW), _mm256_extractf128_pd::<1>(ef1));
            }
        }
        for k in n4..n {
            let r = &mut rows[k].0;
            (r[KX], r[KX + 1], r[KVX], r[KVX + 1]) = (x[k], y[k], vx[k], vy[k]);
            (r[KW], r[KW + 1]) = (w[k], th[k]);
        }
    }
}

/// Four bond records: their particles' kinematic rows and base pointers for the field loads.
struct Block {
    ri: [*const f64; 4],
    rj: [*const f64; 4],
    core: *const f64,
    ext: *const f64,
}

impl Block {
    /// The four bonds `core[..4]`, `ext[..4]`, or None if a slice is short or an index is out of
    /// the rows (the scalar kernel then reports it).
    #[inline(always)]
    fn new(core: &[BondCore], ext: &[BondExt], kin: &KinRows) -> Option<Block> {
        let (c, _) = (core.get(..4)?, ext.get(..4)?);
        let n = kin.rows.len();
        // one branch for the four (the indices are nearly always in range)
        let top = c.iter().fold(0, |m, b| m.max(b.i).max(b.j));
        if top as usize >= n {
            return None;
        }
        let base = kin.rows.as_ptr() as *const f64;
        // SAFETY: every index is below the row count (checked above): in-bounds row pointers
        let row = |k: u32| unsafe { base.add(8 * k as usize) };
        Some(Block {
            ri: [row(c[0].i), row(c[1].i), row(c[2].i), row(c[3].i)],
            rj: [row(c[0].j), row(c[1].j), row(c[2].j), row(c[3].j)],
            core: core.as_ptr() as *const f64,
            ext: ext.as_ptr() as *const f64,
        })
    }

    /// Kinematic words w and w + 1 of the four particles i (`rows` = `self.ri`) or j.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn kin2(rows: &[*const f64; 4], w: usize) -> (__m256d, __m256d) {
        assert!(w + 1 < 8);
        // SAFETY: `new` made each pointer the start of a row of 8 words
        unsafe { rows4(rows, w) }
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

/// Words w and w + 1 of four rows at arbitrary addresses, as `pair` does for evenly spaced
/// records.
///
/// SAFETY: each pointer has words w and w + 1 readable.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn rows4(r: &[*const f64; 4], w: usize) -> (__m256d, __m256d) {
    // SAFETY: the caller's contract
    let (r0, r1, r2, r3) = unsafe {
        (
            _mm_loadu_pd(r[0].add(w)),
            _mm_loadu_pd(r[1].add(w)),
            _mm_loadu_pd(r[2].add(w)),
            _mm_loadu_pd(r[3].add(w)),
        )
    };
    let a = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(r0), r2);
    let b = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(r1), r3);
    (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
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
fn geometry(b: &Block, arm_i: __m256d, dt: f64) -> Geo {
    let ((xi, yi), (xj, yj)) = (Block::kin2(&b.ri, KX), Block::kin2(&b.rj, KX));
    let dx = _mm256_sub_pd(xj, xi);
    let dy = _mm256_sub_pd(yj, yi);
    let d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
    // f64::max(d, 1e-12) gives 1e-12 for a NaN d, as maxpd with the constant second
    let d = _mm256_max_pd(_mm256_sqrt_pd(d2), _mm256_set1_pd(1e-12));
    let inv_d = _mm256_div_pd(_mm256_set1_pd(1.0), d);
    let (nx, ny) = (_mm256_mul_pd(dx, inv_d), _mm256_mul_pd(dy, inv_d));
    let li = _mm256_mul_pd(d, arm_i);
    let lj = _mm256_sub_pd(d, li);
    let ((wi, thi), (wj, thj)) = (Block::kin2(&b.ri, KW), Block::kin2(&b.rj, KW));
    let ((vxi, vyi), (vxj, vyj)) = (Block::kin2(&b.ri, KVX), Block::kin2(&b.rj, KVX));
    let (wli, wlj) = (_mm256_mul_pd(wi, li), _mm256_mul_pd(wj, lj));
    let dvx = _mm256_sub_pd(
        _mm256_add_pd(vxj, _mm256_mul_pd(wlj, ny)),
        _mm256_sub_pd(vxi, _mm256_mul_pd(wli, ny)),
    );
    let dvy = _mm256_sub_pd(
        _mm256_sub_pd(vyj, _mm256_mul_pd(wlj, nx)),
        _mm256_add_pd(vyi, _mm256_mul_pd(wli, nx)),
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
        theta: _mm256_sub_pd(thj, thi),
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
    kin: &KinRows,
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
    let Some(b) = Block::new(core, ext, kin) else {
        return 0;
    };
    let (par_t, arm_i) = b.ext2(PAR_T);
    let g = geometry(&b, arm_i, dt);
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
    kin: &KinRows,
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
    let Some(b) = Block::new(core, ext, kin) else {
        return 0;
    };
    let (_, arm_i) = b.ext2(PAR_T);
    let g = geometry(&b, arm_i, dt);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::world::{Kinematics, Material, Particles, NO_SHEET};

    /// `KinRows::pack` copies every particle's x, y, vx, vy, omega and angle bit for bit into
    /// its row, in the 4-wide body and in the scalar tail (n = 4 k + 0 ... 3), and follows a
    /// change of the particle count.
    #[test]
    fn packed_rows_hold_the_particle_arrays() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: the packed rows are not used");
            return;
        }
        let mut rows = KinRows::default();
        for n in [0usize, 1, 3, 4, 5, 6, 7, 8, 13] {
            let mut p = Particles::default();
            for k in 0..n {
                let k = p.push(
                    1.0 + k as f64,
                    -2.0 * k as f64,
                    0.1,
                    1.0,
                    1.0,
                    Material::Pvb,
                    Kinematics::Dynamic,
                    NO_SHEET,
                ) as usize;
                p.vx[k] = 0.1 + k as f64;
                p.vy[k] = -0.3 * k as f64;
                p.omega[k] = 7.0 + k as f64;
                p.angle[k] = 1e-3 * k as f64 - 0.5;
            }
            let want: Vec<[f64; 6]> = (0..n)
                .map(|k| [p.x[k], p.y[k], p.vx[k], p.vy[k], p.omega[k], p.angle[k]])
                .collect();
            // SAFETY: AVX2 checked above
            unsafe { rows.pack(&Split::new(&mut p)) };
            assert_eq!(rows.rows.len(), n);
            for (k, w) in want.iter().enumerate() {
                let r = &rows.rows[k].0;
                let got = [r[KX], r[KX + 1], r[KVX], r[KVX + 1], r[KW], r[KW + 1]];
                assert_eq!(
                    got.map(f64::to_bits),
                    w.map(f64::to_bits),
                    "n {n} particle {k}"
                );
            }
        }
    }
}
