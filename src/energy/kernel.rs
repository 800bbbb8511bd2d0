//! The lattice-structured force kernel: the same energy, forces and virial as the triangle-list
//! reference in [`super`], evaluated row by row on the regular lattice so that the compiler can
//! vectorize it (no index lists, no gathers: every neighbour is a fixed offset in a row array).
//!
//! ## Cells and their two kinds
//!
//! Cell `(i, j)` has corners `00 = (i, j)`, `10 = (i+1, j)`, `01 = (i, j+1)`, `11 = (i+1, j+1)` and owns
//! three bonds — bottom `00–10`, left `00–01` and its diagonal — and three hinges — its diagonal, its
//! bottom edge (shared with the cell below) and its left edge (shared with the cell to the left).
//! That is 3 bonds and 3 hinges per node, each counted once. With `i + j` even ("E" cells) the
//! diagonal is `00–11` and the triangles are `T0 = [00, 10, 11]`, `T1 = [00, 11, 01]`; with `i + j`
//! odd ("O" cells) it is `10–01` and `T0 = [00, 10, 01]`, `T1 = [10, 11, 01]` (docs/model.md §1). In both
//! kinds T0 holds the bottom edge and T1 the top edge, so the neighbours of a cell's triangles are
//!
//! ```text
//! E:  T0 ~ T1(i,j), T1(i,j−1), T0(i+1,j)      T1 ~ T0(i,j), T0(i,j+1), T1(i−1,j)
//! O:  T0 ~ T1(i,j), T1(i,j−1), T0(i−1,j)      T1 ~ T0(i,j), T0(i,j+1), T1(i+1,j)
//! ```
//!
//! and the owned left hinge is `T1–T1(i−1,j)` for E cells, `T0–T0(i−1,j)` for O cells.
//!
//! ## Data layout
//!
//! Columns are split by parity: lane `m` of a row holds the even column `i = 2m` ("A", an E cell on
//! even rows) and the odd column `i = 2m+1` ("B"). Per node row, positions are stored as six planes
//! `x, y, z` of A and of B (structure of arrays), extended periodically past `m = L_N/2 − 1`, and a
//! block holds the node rows it needs in periodic order, so that the cell loops read `r(i+1)` and
//! `r(j+1)` at fixed offsets and never wrap. Rows are padded to whole lane groups (one register
//! wide, see [`for_cpu`]).
//! The minimum image is taken once per node, when it is packed ([`pack_row`]): the f64 kernel packs
//! positions moved by whole box lengths to lie within `L/2` of their lattice sites (unchanged if
//! they already do), the f32 kernel the displacements from the lattice sites. A separation in the
//! cell loops is then a plain difference: in f32 plus the bond's nominal vector, in f64 minus the
//! box length on the bonds across the seams ([`Seams`]), which reproduces `d − L·round(d/L)` bit
//! for bit. So positions may be wrapped or unwrapped, inside or outside the box, and pucker's own
//! trajectories have the bits of a kernel that takes the image on every separation. This needs
//! every node within `L (1/4 − 1/(2 L_N))` per axis of its lattice site (relative to node 0's);
//! the packing checks it, and a sheet torn further is left to the reference loop (the evaluation
//! returns `None`). Taking the image in the cell loops (3.5 separations per cell, twice) cost a
//! quarter of the f64 kernel on AVX2.
//! Unit normals and `1/|N|` of both triangles of every cell are stored the same way, with one ghost
//! lane on each side. The square roots and divisions (5 and 2 per node, one division per cell for
//! the three `1/l` of its bonds and one for its two `1/|N|`) are the costliest instructions.
//!
//! ## Instruction sets
//!
//! The loops are written over lane groups (`for l in 0..L` on fixed-size arrays), which the
//! compiler vectorizes; each block is compiled for AVX-512F, for AVX2 and for the crate's baseline,
//! and the widest the CPU supports is chosen at run time (the one `unsafe` call; at L_N = 96 on one
//! core of the development machine AVX-512 gave 51 M node-evaluations/s, AVX2 35 M, baseline 12 M).
//! A lane group is one register of that set ([`for_cpu`]): 8 f64 lanes with AVX-512, 4 otherwise.
//! Groups of two AVX2 registers (the AVX-512 width) spill on AVX2's sixteen registers and pad short
//! rows more (L_N = 24: 12 column pairs in two groups of 8); one-register groups made the AVX2
//! kernel 15–20 % faster on one core of an AMD EPYC (docs/performance.md). The bits are the same.
//!
//! ## Passes
//!
//! 1. pack positions into the planes (the minimum image, once per node);
//! 2. triangle normals `n = N/|N|`, `N = e1 × e2`, cell by cell;
//! 3. per cell: the three bond forces and, per triangle, the bending forces `f_b = e2 × G`,
//!    `f_c = G × e1`, `f_a = −f_b − f_c` with `G = κ̂ (M − (M·n) n)/|N|`, M the sum of the three
//!    neighbouring unit normals (the same evaluators as the reference); these go to the four corners,
//!    and node row j sums, in a fixed order, the corners of cell rows j and j − 1.
//!
//! Without forces ([`Kernel::energy`], the energy of a frame for `pucker-analyze reduce`), pass 2 also
//! sums the bonds' stretching energy from the edges it takes for the normals, and pass 3 only sums
//! the hinges' `κ̂ (1 − n·n)`: the same expressions in the same order, so the same energy bits, for
//! about half the work.
//!
//! All three passes run block by block, in parallel, with [`block_rows`] cell rows per block (about
//! eight blocks per sheet): a block packs its node rows plus one below and two above, computes the
//! normals of its cell rows plus one below and one above, then its forces, all in scratch that stays
//! in cache, so an evaluation is one parallel pass. The normals live in a ring of three rows, each
//! computed just before the first cell row that reads it, so a block's working set is its packed
//! positions plus a few rows (about 60 kB at L_N = 96) and the integrator's node arrays stay in L2.
//! A block's first node row lacks the top-corner
//! forces of the cell row below it, which the block before it leaves in its scratch; they are added
//! after the parallel pass in the same order as everywhere else. Energy and virial are
//! summed per lane within a block and then over lanes and blocks in index order, so the result does
//! not depend on the number of threads — nor on the instruction set, since no fused multiply–add is
//! used and vector lanes compute exactly what a scalar loop would.

// Lane loops (`for l in 0..L`) index several lane arrays at once: that is the shape the
// compiler turns into one vector instruction per statement.
#![allow(clippy::needless_range_loop)]

use super::{Compute, Evaluation, bond_virial, hinge_energy, triangle_bending_forces, triangle_virial};
use crate::geometry::{PeriodicBox, Real, Vec3, add, cross, dot, scale, sub};
use crate::simd::Isa;
use crate::lattice::Lattice;
use rayon::prelude::*;

/// Corner forces of one lane group: corners 00, 10, 01, 11, each x, y, z.
type Corners<T, const L: usize> = [[T; L]; CORNER_PLANES];
/// Per-lane sums of one lane group, always in f64 (energies and virial are accumulated in f64
/// whatever the kernel's type).
type Sums<const L: usize> = [[f64; L]; SUMS];
/// Fewest cell rows per parallel block (see [`block_rows`]).
const MIN_BLOCK_ROWS: usize = 8;
/// Below this many nodes the blocks run on the calling thread (same results, no scheduling cost).
const PARALLEL_NODES: usize = 1024;
/// Position planes per row: x, y, z of column A, then of column B.
const POSITION_PLANES: usize = 6;
/// Normal planes per row: for column A then B, for T0 then T1: n_x, n_y, n_z, 1/|N|.
const NORMAL_PLANES: usize = 16;
/// Corner-force planes per column: corners 00, 10, 01, 11, each x, y, z.
const CORNER_PLANES: usize = 12;
/// Per-lane sums: stretching energy, bending energy, W_xx, W_yy, W_xy.
const SUMS: usize = 5;

/// Constants of one evaluation.
#[derive(Clone, Copy)]
struct Setup<T> {
    /// Nodes per side L_N.
    n_side: usize,
    /// Cells of each column parity per row, `L_N/2`.
    half: usize,
    /// Lane groups per row, `⌈half / L⌉`.
    chunks: usize,
    /// Position plane length: `chunks·L + 1` (one lane of periodic extension).
    pos_width: usize,
    /// Normal plane length: `chunks·L + 2` (a ghost lane on each side).
    normal_width: usize,
    k: T,
    kappa: T,
    /// Rest lengths `[bottom, left, diagonal]` by `[j mod 2][i mod 2]`.
    rest: [[[T; 3]; 2]; 2],
    /// Box lengths `Lx`, `Ly` and their inverses, for the minimum image of [`pack_row`].
    len: [f64; 2],
    inv_len: [f64; 2],
    /// Box lengths in `T`, for the separations across the seams ([`packed_sep`]).
    box_len: [T; 2],
    /// Lattice vectors `a_x = Lx/L_N`, `a_y = Ly/L_N`, in f64 and in `T` (the nominal bond vectors).
    site: [f64; 2],
    nominal: [T; 2],
    /// The lattice's origin `o`: node 0's position rounded to whole lattice vectors.
    origin: [f64; 2],
    /// Largest `|u_x|`, `|u_y|` the cell loops can take without a minimum image:
    /// `L (1/4 − 1/(2 L_N))` per axis (see [`pack_row`]).
    limit: [f64; 2],
}

/// Three planes (x, y, z) viewed as lane groups.
#[derive(Clone, Copy)]
struct Planes<'a, T, const L: usize> {
    x: &'a [[T; L]],
    y: &'a [[T; L]],
    z: &'a [[T; L]],
}

/// One lane group of three planes.
#[derive(Clone, Copy)]
struct Group3<'a, T, const L: usize> {
    x: &'a [T; L],
    y: &'a [T; L],
    z: &'a [T; L],
}

impl<'a, T: Real, const L: usize> Planes<'a, T, L> {
    /// Planes `first, first+1, first+2` of a row with plane length `width`, from slot `offset`,
    /// `chunks` lane groups long.
    #[inline(always)]
    fn window(row: &'a [T], width: usize, first: usize, offset: usize, chunks: usize) -> Planes<'a, T, L> {
        Planes {
            x: lanes(row, width, first, offset, chunks),
            y: lanes(row, width, first + 1, offset, chunks),
            z: lanes(row, width, first + 2, offset, chunks),
        }
    }

    #[inline(always)]
    fn group(&self, c: usize) -> Group3<'a, T, L> {
        Group3 { x: &self.x[c], y: &self.y[c], z: &self.z[c] }
    }
}

impl<T: Real, const L: usize> Group3<'_, T, L> {
    #[inline(always)]
    fn at(&self, l: usize) -> [T; 3] {
        [self.x[l], self.y[l], self.z[l]]
    }
}

/// Plane `plane` of a row (plane length `width`) from slot `offset`, as `chunks` lane groups.
#[inline(always)]
fn lanes<T, const L: usize>(row: &[T], width: usize, plane: usize, offset: usize, chunks: usize) -> &[[T; L]] {
    let start = plane * width + offset;
    row[start..start + chunks * L].as_chunks::<L>().0
}

/// Edge vectors of one cell (minimum image): its three bonds and the edges `(e1, e2)` of T0 and T1
/// from their first vertex.
struct CellEdges<T> {
    bottom: [T; 3],
    left: [T; 3],
    diagonal: [T; 3],
    t0: [[T; 3]; 2],
    t1: [[T; 3]; 2],
}

/// Separation `r_b − r_a` of packed positions ([`pack_row`]), the minimum image: with
/// [`Real::RELATIVE`], the difference of the displacements from the lattice sites plus the bond's
/// nominal vector `(ox, oy)` (in units of the lattice vectors); in f64 the difference of positions
/// that are continuous but across the seams, minus the whole box lengths `k L` of the minimum image
/// there (`seam`: `k L` in x for `ox = 1` and for `ox = −1`, in y for `oy = 1`; see [`Seams`]).
/// Where `k = 0` this subtracts `+0`, so the result is bit for bit `d − L·round(d/L)`.
#[inline(always)]
fn packed_sep<T: Real>(s: &Setup<T>, a: [T; 3], b: [T; 3], (ox, oy): (i8, i8), seam: [T; 3]) -> [T; 3] {
    let d = sub(b, a);
    if T::RELATIVE {
        let unit = |o: i8, v: T| if o > 0 { v } else if o < 0 { -v } else { T::default() };
        [d[0] + unit(ox, s.nominal[0]), d[1] + unit(oy, s.nominal[1]), d[2]]
    } else {
        let x = match ox {
            1 => d[0] - seam[0],
            -1 => d[0] - seam[1],
            _ => d[0],
        };
        [x, if oy == 1 { d[1] - seam[2] } else { d[1] }, d[2]]
    }
}

/// The whole box lengths `k L` that the f64 kernel's separations subtract across the seams, for
/// the cells of one column parity in one cell row: in x, on the B cell of the last column pair
/// (lane `half − 1`, which reaches column 0 through the periodic extension: `k = −1` for its bonds
/// from B to A, `+1` for the O diagonal from A to B); in y, on the cell rows −1 and `L_N − 1`
/// (`k = −1` for the bonds going up). Elsewhere `+0`.
#[derive(Clone, Copy)]
struct Seams<T, const L: usize> {
    /// The lane group that holds lane `half − 1`, and its x terms for `ox = 1` and `ox = −1`.
    group: usize,
    x: [[T; L]; 2],
    /// The y term of this cell row.
    y: T,
}

impl<T: Real, const L: usize> Seams<T, L> {
    /// The seams of column `column` (0 = A, 1 = B) of a cell row, across the seam in y if `across_y`.
    fn new(s: &Setup<T>, column: usize, across_y: bool) -> Seams<T, L> {
        let (lane, zero) = ((s.half - 1) % L, T::default());
        let at = |v: T| std::array::from_fn(|l| if l == lane && column == 1 { v } else { zero });
        Seams { group: (s.half - 1) / L, x: [at(-s.box_len[0]), at(s.box_len[0])], y: if across_y { -s.box_len[1] } else { zero } }
    }

    /// The seams of both columns of the cell rows that do not (index 0) and that do (1) reach
    /// across the seam in y; built once per block.
    fn table(s: &Setup<T>) -> [[Seams<T, L>; 2]; 2] {
        [false, true].map(|across_y| [0, 1].map(|column| Seams::new(s, column, across_y)))
    }

    /// The terms of lane group `c`: `[x for ox = 1, x for ox = −1, y]`, per lane.
    #[inline(always)]
    fn group(&self, c: usize) -> [[T; L]; 3] {
        let zero = [T::default(); L];
        let [a, b] = if c == self.group { self.x } else { [zero; 2] };
        [a, b, [self.y; L]]
    }
}

/// Edges of an E cell (`EVEN = true`: diagonal `00–11`) or an O cell (diagonal `10–01`).
#[inline(always)]
fn cell_edges<T: Real, const EVEN: bool>(s: &Setup<T>, p: [[T; 3]; 4], seam: [T; 3]) -> CellEdges<T> {
    let [p00, p10, p01, p11] = p;
    let sep = |a, b, o| packed_sep(s, a, b, o, seam);
    let bottom = sep(p00, p10, (1, 0));
    let left = sep(p00, p01, (0, 1));
    if EVEN {
        let diagonal = sep(p00, p11, (1, 1));
        CellEdges { bottom, left, diagonal, t0: [bottom, diagonal], t1: [diagonal, left] }
    } else {
        let diagonal = sep(p10, p01, (-1, 1));
        let right = sep(p10, p11, (0, 1));
        CellEdges { bottom, left, diagonal, t0: [bottom, left], t1: [right, diagonal] }
    }
}

/// Unit normals `n = N/|N|` and `1/|N|` of both triangles of a cell, `N = e1 × e2`, as in
/// [`super::triangle_normal`] but with one division for the two reciprocals:
/// `1/|N0| = |N1|/(|N0||N1|)` and vice versa (the divider is the scarcest unit; this costs a few ulp).
#[inline(always)]
fn triangle_normals<T: Real>(e: &CellEdges<T>) -> ([[T; 3]; 2], [T; 2]) {
    let (big0, big1) = (cross(e.t0[0], e.t0[1]), cross(e.t1[0], e.t1[1]));
    let (len0, len1) = (dot(big0, big0).sqrt(), dot(big1, big1).sqrt());
    let inv = T::from_f64(1.0) / (len0 * len1);
    let (inv0, inv1) = (len1 * inv, len0 * inv);
    ([scale(inv0, big0), scale(inv1, big1)], [inv0, inv1])
}

/// Energies `(k/2)(l − a)²` and forces `k (l − a) d/l` on the first node of a cell's three bonds, as
/// in [`super::bond_term`] but with one division for the three `1/l` (`1/l0 = l1 l2/(l0 l1 l2)`, …).
#[inline(always)]
fn cell_bonds<T: Real>(d0: [T; 3], d1: [T; 3], d2: [T; 3], rest: [T; 3], k: T) -> ([T; 3], [[T; 3]; 3]) {
    let (l0, l1, l2) = (dot(d0, d0).sqrt(), dot(d1, d1).sqrt(), dot(d2, d2).sqrt());
    let inv = T::from_f64(1.0) / (l0 * l1 * l2);
    let inv_len = [l1 * l2 * inv, l0 * l2 * inv, l0 * l1 * inv];
    let stretch = [l0 - rest[0], l1 - rest[1], l2 - rest[2]];
    let energy = stretch.map(|s| T::from_f64(0.5) * k * s * s);
    let force = [
        scale(k * stretch[0] * inv_len[0], d0),
        scale(k * stretch[1] * inv_len[1], d1),
        scale(k * stretch[2] * inv_len[2], d2),
    ];
    (energy, force)
}

/// Corner positions of the cells of one column parity in one cell row.
#[derive(Clone, Copy)]
struct CellCorners<'a, T, const L: usize> {
    p00: Planes<'a, T, L>,
    p10: Planes<'a, T, L>,
    p01: Planes<'a, T, L>,
    p11: Planes<'a, T, L>,
}

impl<'a, T: Real, const L: usize> CellCorners<'a, T, L> {
    /// Corners of column `column` (0 = A, 1 = B) of the cell row between node rows `lower`, `upper`.
    #[inline(always)]
    fn new(s: &Setup<T>, lower: &'a [T], upper: &'a [T], column: usize) -> CellCorners<'a, T, L> {
        let (w, c) = (s.pos_width, s.chunks);
        // A: 00 = A(m), 10 = B(m). B: 00 = B(m), 10 = A(m+1).
        let (first0, first1, offset1) = if column == 0 { (0, 3, 0) } else { (3, 0, 1) };
        CellCorners {
            p00: Planes::window(lower, w, first0, 0, c),
            p10: Planes::window(lower, w, first1, offset1, c),
            p01: Planes::window(upper, w, first0, 0, c),
            p11: Planes::window(upper, w, first1, offset1, c),
        }
    }
}

/// Pass 2 for the cells of one column parity in one row: unit normals and `1/|N|` of T0 and T1.
/// With `BONDS` (the energy-only path), also the stretching energy of the cells' three bonds from
/// the same edges, added to the per-lane sums `sums[c][0]` exactly as [`cell_forces`] adds it.
#[inline(always)]
fn cell_normals<T: Real, const L: usize, const EVEN: bool, const BONDS: bool>(
    s: &Setup<T>,
    corners: CellCorners<'_, T, L>,
    seams: &Seams<T, L>,
    out: &mut [T],
    rest: [T; 3],
    sums: &mut [Sums<L>],
) {
    let (k, half, width) = (s.k, T::from_f64(0.5), s.normal_width);
    for c in 0..s.chunks {
        let seam = seams.group(c);
        let (q00, q10, q01, q11) =
            (corners.p00.group(c), corners.p10.group(c), corners.p01.group(c), corners.p11.group(c));
        let mut o = [[T::default(); L]; 8];
        let mut stretch = [T::default(); L];
        for l in 0..L {
            let e = cell_edges::<T, EVEN>(s, [q00.at(l), q10.at(l), q01.at(l), q11.at(l)], [seam[0][l], seam[1][l], seam[2][l]]);
            let ([n0, n1], [i0, i1]) = triangle_normals(&e);
            [o[0][l], o[1][l], o[2][l], o[3][l]] = [n0[0], n0[1], n0[2], i0];
            [o[4][l], o[5][l], o[6][l], o[7][l]] = [n1[0], n1[1], n1[2], i1];
            if BONDS {
                let [s_b, s_l, s_d] =
                    [(e.bottom, rest[0]), (e.left, rest[1]), (e.diagonal, rest[2])].map(|(d, a)| dot(d, d).sqrt() - a);
                stretch[l] = half * k * s_b * s_b + half * k * s_l * s_l + half * k * s_d * s_d;
            }
        }
        // Plane p of this column, slot c·L + 1 (after the ghost lane).
        for (p, plane) in o.iter().enumerate() {
            out[p * width + 1 + c * L..][..L].copy_from_slice(plane);
        }
        if BONDS {
            for l in 0..L {
                sums[c][0][l] += stretch[l].to_f64();
            }
        }
    }
}

/// Pass 2 for one cell row (E cells in column A if `even`; the seams of columns A and B) between
/// the packed node rows `lower` and `upper`: normals into `out` (one normal row), ghost lanes
/// included; with `BONDS`, the stretching energy of the row (rest lengths `rest` of columns A and
/// B) into `sums`.
#[inline(always)]
fn normals_row<T: Real, const L: usize, const BONDS: bool>(
    s: &Setup<T>,
    (even, [sa, sb]): (bool, &[Seams<T, L>; 2]),
    lower: &[T],
    upper: &[T],
    out: &mut [T],
    rest: [[T; 3]; 2],
    sums: &mut [Sums<L>],
) {
    let width = s.normal_width;
    let (a, b) = out.split_at_mut(8 * width);
    let (ca, cb) = (CellCorners::<T, L>::new(s, lower, upper, 0), CellCorners::<T, L>::new(s, lower, upper, 1));
    if even {
        cell_normals::<T, L, true, BONDS>(s, ca, sa, a, rest[0], sums);
        cell_normals::<T, L, false, BONDS>(s, cb, sb, b, rest[1], sums);
    } else {
        cell_normals::<T, L, false, BONDS>(s, ca, sa, a, rest[0], sums);
        cell_normals::<T, L, true, BONDS>(s, cb, sb, b, rest[1], sums);
    }
    // Ghost lanes: slot m + 1 holds lane m; slot 0 is lane half − 1, and the slots of lanes
    // `half..` (padding included) continue the row periodically.
    for plane in out.chunks_exact_mut(width) {
        plane[0] = plane[s.half];
        for slot in s.half + 1..width {
            plane[slot] = plane[slot - s.half];
        }
    }
}

/// Pass 1 for node row `j`: positions into the six planes of `row`, extended periodically in x.
/// Returns whether every node of the row is within [`Setup::limit`] of its lattice site. `image`
/// says whether an earlier row of the block needed the minimum image (see [`place`]).
///
/// Node `(i, j)` has the site `s = o + (i a_x, j a_y)` and the displacement `u = r − s − k L`, the
/// whole numbers of box lengths `k = round((r − s)/L)` (x and y) taking the minimum image once per
/// node. It is packed as `u` with [`Real::RELATIVE`], else as `r − k L` (`r` itself for positions
/// that need no wrapping). A bond's packed difference is then its nominal vector (at most one
/// lattice vector per axis; in f64 but across the seams, see [`Seams`]) plus `u_b − u_a`:
/// while `|u| < L (1/4 − 1/(2 L_N))` on every node, it is below `L/2` per axis, so it is the minimum
/// image without one. A sheet torn further is evaluated by the reference loop.
#[inline(always)]
fn pack_row<T: Real>(s: &Setup<T>, j: usize, nodes: &[Vec3], raw: &mut [f64], row: &mut [T], image: &mut bool) -> bool {
    let half = s.half;
    let nodes = &nodes[..2 * half];
    // Columns A and B as six f64 planes x, y, z of A, then of B, so that the loops below vectorize.
    let mut raw = raw.chunks_exact_mut(half);
    let raw: [&mut [f64]; POSITION_PLANES] = std::array::from_fn(|_| raw.next().expect("six planes"));
    for m in 0..half {
        for c in 0..3 {
            raw[c][m] = nodes[2 * m][c];
            raw[3 + c][m] = nodes[2 * m + 1][c];
        }
    }
    let y_site = s.origin[1] + j as f64 * s.site[1];
    let mut outside = 0;
    for (p, (raw, out)) in raw.iter().zip(row.chunks_exact_mut(s.pos_width)).enumerate() {
        let (column, axis) = (p / 3, p % 3);
        let out = &mut out[..half];
        match axis {
            0 => outside += place(raw, out, |m| s.origin[0] + (2 * m + column) as f64 * s.site[0], s.len[0], s.inv_len[0], s.limit[0], image),
            1 => outside += place(raw, out, |_| y_site, s.len[1], s.inv_len[1], s.limit[1], image),
            _ => out.iter_mut().zip(raw.iter()).for_each(|(o, &r)| *o = T::from_f64(r)),
        }
    }
    for plane in row.chunks_exact_mut(s.pos_width) {
        for slot in half..s.pos_width {
            plane[slot] = plane[slot - half];
        }
    }
    outside == 0
}

/// One axis of one column in [`pack_row`]: coordinates `raw` with sites `site(m)`, box length
/// `len` (inverse `inv`), packed into `out` as `u` or as `r − k len`. Returns how many nodes are
/// not within `limit` of their site (a NaN coordinate counts).
///
/// Nodes all within `limit` of their sites have `k = 0` throughout, so until `image` is set they are
/// packed without the rounding (as `t` or `r`, the values the rounding gives there); the first
/// coordinates with a node outside are packed again with it and set `image`, after which the
/// block's rows are packed with the rounding alone. pucker's own runs never wrap, so their rows
/// take the first loop alone (about half the operations of the second); a wrapped file, such as
/// HOOMD's, has a node across the box edge in nearly every row and pays the first loop once per
/// block.
// `!(t.abs() < limit)`, not `>=`: a NaN coordinate counts as outside.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
#[inline(always)]
fn place<T: Real>(raw: &[f64], out: &mut [T], site: impl Fn(usize) -> f64, len: f64, inv: f64, limit: f64, image: &mut bool) -> usize {
    let mut outside = 0;
    if !*image {
        for (m, (&r, o)) in raw.iter().zip(out.iter_mut()).enumerate() {
            let t = r - site(m);
            outside += usize::from(!(t.abs() < limit));
            *o = T::from_f64(if T::RELATIVE { t } else { r });
        }
        if outside == 0 {
            return 0;
        }
        *image = true;
        outside = 0;
    }
    for (m, (&r, o)) in raw.iter().zip(out.iter_mut()).enumerate() {
        let t = r - site(m);
        let k = Real::round_ties_even(t * inv);
        let u = t - len * k;
        outside += usize::from(!(u.abs() < limit));
        *o = T::from_f64(if T::RELATIVE { u } else { r - len * k });
    }
    outside
}

/// The normal planes one cell column reads in pass 3.
#[derive(Clone, Copy)]
struct CellNormals<'a, T, const L: usize> {
    /// Own T0 and T1: n_x, n_y, n_z and 1/|N|.
    t0: Planes<'a, T, L>,
    inv0: &'a [[T; L]],
    t1: Planes<'a, T, L>,
    inv1: &'a [[T; L]],
    /// T1 of the cell below and T0 of the cell above.
    below1: Planes<'a, T, L>,
    above0: Planes<'a, T, L>,
    /// The in-row neighbours: of T0 (E: T0 of the cell to the right; O: to the left) and of T1
    /// (E: T1 of the cell to the left; O: to the right).
    side0: Planes<'a, T, L>,
    side1: Planes<'a, T, L>,
}

impl<'a, T: Real, const L: usize> CellNormals<'a, T, L> {
    /// Normals seen by column `column` (0 = A, 1 = B) of a cell row whose kind is E if `even`.
    #[inline(always)]
    fn new(s: &Setup<T>, below: &'a [T], own: &'a [T], above: &'a [T], column: usize, even: bool) -> CellNormals<'a, T, L> {
        let (w, c) = (s.normal_width, s.chunks);
        let own_base = column * 8;
        let other_base = 8 - own_base;
        // Slot m + 1 is lane m. A(m) has neighbours B(m − 1) (left) and B(m) (right);
        // B(m) has A(m) (left) and A(m + 1) (right).
        let (left, right) = if column == 0 { (0, 1) } else { (1, 2) };
        let (side0_offset, side1_offset) = if even { (right, left) } else { (left, right) };
        CellNormals {
            t0: Planes::window(own, w, own_base, 1, c),
            inv0: lanes(own, w, own_base + 3, 1, c),
            t1: Planes::window(own, w, own_base + 4, 1, c),
            inv1: lanes(own, w, own_base + 7, 1, c),
            below1: Planes::window(below, w, own_base + 4, 1, c),
            above0: Planes::window(above, w, own_base, 1, c),
            side0: Planes::window(own, w, other_base, side0_offset, c),
            side1: Planes::window(own, w, other_base + 4, side1_offset, c),
        }
    }
}

/// Pass 3 for the cells of one column parity in one row: bond and bending forces on the four
/// corners (`corners`: 00, 10, 01, 11, each x, y, z) and the per-lane virial sums, and with
/// `ENERGY` the energy sums (without, they stay zero: what an MD step needs, in fewer operations).
#[inline(always)]
fn cell_forces<T: Real, const L: usize, const EVEN: bool, const ENERGY: bool>(
    s: &Setup<T>,
    rest: [T; 3],
    (pos, seams): (CellCorners<'_, T, L>, &Seams<T, L>),
    nrm: CellNormals<'_, T, L>,
    corners: &mut [Corners<T, L>],
    sums: &mut [Sums<L>],
) {
    let (k, kappa) = (s.k, s.kappa);
    for c in 0..s.chunks {
        let seam = seams.group(c);
        let (q00, q10, q01, q11) = (pos.p00.group(c), pos.p10.group(c), pos.p01.group(c), pos.p11.group(c));
        let (t0, t1, below1, above0) = (nrm.t0.group(c), nrm.t1.group(c), nrm.below1.group(c), nrm.above0.group(c));
        let (side0, side1, inv0, inv1) = (nrm.side0.group(c), nrm.side1.group(c), &nrm.inv0[c], &nrm.inv1[c]);
        let mut o = [[T::default(); L]; CORNER_PLANES];
        // This cell's terms in `T`, added to the f64 sums in a loop of their own (one type per loop
        // keeps every statement of the lane loop one full-width vector instruction).
        let mut terms = [[T::default(); L]; SUMS];
        for l in 0..L {
            let e = cell_edges::<T, EVEN>(s, [q00.at(l), q10.at(l), q01.at(l), q11.at(l)], [seam[0][l], seam[1][l], seam[2][l]]);
            // Bonds: force on the first node, its negative on the second.
            let ([es_b, es_l, es_d], [fb, fl, fd]) = cell_bonds(e.bottom, e.left, e.diagonal, rest, k);
            // Bending: M = sum of the three neighbouring unit normals of each triangle.
            let (n0, n1, nb, na, s0, s1) = (t0.at(l), t1.at(l), below1.at(l), above0.at(l), side0.at(l), side1.at(l));
            let m0 = add(add(n1, nb), s0);
            let m1 = add(add(n0, na), s1);
            let [a0, b0, c0] = triangle_bending_forces(n0, inv0[l], m0, e.t0[0], e.t0[1], kappa);
            let [a1, b1, c1] = triangle_bending_forces(n1, inv1[l], m1, e.t1[0], e.t1[1], kappa);
            if ENERGY {
                let own_left = if EVEN { hinge_energy(n1, s1, kappa) } else { hinge_energy(n0, s0, kappa) };
                terms[0][l] = es_b + es_l + es_d;
                terms[1][l] = hinge_energy(n0, n1, kappa) + hinge_energy(n0, nb, kappa) + own_left;
            }
            // Corners. E: T0 = [00, 10, 11], T1 = [00, 11, 01], diagonal 00–11.
            //          O: T0 = [00, 10, 01], T1 = [10, 11, 01], diagonal 10–01.
            let (f00, f10, f01, f11) = if EVEN {
                (
                    add(add(add(fb, fl), fd), add(a0, a1)),
                    sub(b0, fb),
                    sub(c1, fl),
                    add(sub(c0, fd), b1),
                )
            } else {
                (add(add(fb, fl), a0), add(sub(fd, fb), add(b0, a1)), sub(add(c0, c1), add(fl, fd)), b1)
            };
            for (q, v) in [f00, f10, f01, f11].into_iter().enumerate() {
                o[3 * q][l] = v[0];
                o[3 * q + 1][l] = v[1];
                o[3 * q + 2][l] = v[2];
            }
            // Virial (bonds: force −f on the second node at separation d).
            let wb = add(add(bond_virial(fb, e.bottom), bond_virial(fl, e.left)), bond_virial(fd, e.diagonal));
            let wt = add(triangle_virial(b0, c0, e.t0[0], e.t0[1]), triangle_virial(b1, c1, e.t1[0], e.t1[1]));
            terms[2][l] = wb[0] + wt[0];
            terms[3][l] = wb[1] + wt[1];
            terms[4][l] = wb[2] + wt[2];
        }
        for (acc, term) in sums[c].iter_mut().zip(&terms).skip(if ENERGY { 0 } else { 2 }) {
            for l in 0..L {
                acc[l] += term[l].to_f64();
            }
        }
        corners[c] = o;
    }
}

/// Pass 3 without forces, for [`Kernel::energy`]: the bending energy of the three owned hinges of
/// the cells of one column parity in one row, into the per-lane sums (the stretching energy was
/// added in pass 2; the virial sums stay zero). The expressions and their order are those of
/// [`cell_forces`], so the energies agree bit for bit.
#[inline(always)]
fn cell_energies<T: Real, const L: usize, const EVEN: bool>(s: &Setup<T>, nrm: CellNormals<'_, T, L>, sums: &mut [Sums<L>]) {
    let kappa = s.kappa;
    for c in 0..s.chunks {
        let (t0, t1, below1) = (nrm.t0.group(c), nrm.t1.group(c), nrm.below1.group(c));
        let (side0, side1) = (nrm.side0.group(c), nrm.side1.group(c));
        let mut bend = [T::default(); L];
        for l in 0..L {
            let (n0, n1, nb) = (t0.at(l), t1.at(l), below1.at(l));
            let own_left = if EVEN { hinge_energy(n1, side1.at(l), kappa) } else { hinge_energy(n0, side0.at(l), kappa) };
            bend[l] = hinge_energy(n0, n1, kappa) + hinge_energy(n0, nb, kappa) + own_left;
        }
        for l in 0..L {
            sums[c][1][l] += bend[l].to_f64();
        }
    }
}

/// Scratch of one block.
#[derive(Clone)]
struct BlockScratch<T, const L: usize> {
    /// Packed positions of the block's node rows and one below, two above.
    packed: Vec<T>,
    /// One node row's coordinates in f64 planes, on their way into `packed`.
    raw: Vec<f64>,
    /// Normals of three consecutive cell rows (a ring: local cell row t in slot t mod 3).
    normals: Vec<T>,
    /// Corner forces of columns A and B, per lane group.
    corners_a: Vec<Corners<T, L>>,
    corners_b: Vec<Corners<T, L>>,
    /// Top-corner forces of the last cell row, per lane group, for the nodes of the row above:
    /// column A x, y, z, then column B.
    top: Vec<[[T; L]; 6]>,
    /// Per-lane sums of the block.
    sums: Vec<Sums<L>>,
}

impl<T: Real, const L: usize> BlockScratch<T, L> {
    fn new(s: &Setup<T>, rows: usize) -> BlockScratch<T, L> {
        let zero = T::default();
        BlockScratch {
            packed: vec![zero; (rows + 3) * POSITION_PLANES * s.pos_width],
            raw: vec![0.0; POSITION_PLANES * s.half],
            normals: vec![zero; 3 * NORMAL_PLANES * s.normal_width],
            corners_a: vec![[[zero; L]; CORNER_PLANES]; s.chunks],
            corners_b: vec![[[zero; L]; CORNER_PLANES]; s.chunks],
            top: vec![[[zero; L]; 6]; s.chunks],
            sums: vec![[[0.0; L]; SUMS]; s.chunks],
        }
    }
}

/// Node forces of one row from the corner forces of the cell row above it (bottom corners) and of
/// the cell row below it (top corners, kept in `scratch.top` from the previous call; missing for the
/// first row of a block, `first`): node `(2m, j)` is corner 00 of A(m) and 10 of B(m − 1), node
/// `(2m + 1, j)` is 10 of A(m) and 00 of B(m); the top corners 01, 11 go to row j + 1 the same way.
/// Summation order, the same for every node: `(bottom pair) + (top pair)`.
#[inline(always)]
fn combine_row<T: Real, const L: usize>(
    s: &Setup<T>, a: &[Corners<T, L>], b: &[Corners<T, L>], tops: &mut [[[T; L]; 6]], first: bool, out_row: &mut [Vec3],
) {
    let zero = T::default();
    let last = s.half - 1;
    for c in 0..s.chunks {
        let (ca, cb) = (&a[c], &b[c]);
        // Plane q of B(m − 1): lane l − 1 of this group, and before lane 0 the last lane of the
        // group before (of B(half − 1) for the first group).
        let before = |q: usize| -> [T; L] {
            let mut lanes = [zero; L];
            lanes[0] = if c == 0 { b[last / L][q][last % L] } else { b[c - 1][q][L - 1] };
            lanes[1..].copy_from_slice(&cb[q][..L - 1]);
            lanes
        };
        let below = if first { [[zero; L]; 6] } else { tops[c] };
        let mut node = [[zero; L]; 6];
        let mut top = [[zero; L]; 6];
        for comp in 0..3 {
            // Corner q's component comp is plane 3 q + comp: 00, 10, 01, 11.
            let (b10, b11) = (before(3 + comp), before(9 + comp));
            for l in 0..L {
                node[comp][l] = (ca[comp][l] + b10[l]) + below[comp][l];
                node[3 + comp][l] = (ca[3 + comp][l] + cb[comp][l]) + below[3 + comp][l];
                top[comp][l] = ca[6 + comp][l] + b11[l];
                top[3 + comp][l] = ca[9 + comp][l] + cb[6 + comp][l];
            }
        }
        tops[c] = top;
        let base = c * L;
        for l in 0..L.min(s.half.saturating_sub(base)) {
            out_row[2 * (base + l)] = [node[0][l].to_f64(), node[1][l].to_f64(), node[2][l].to_f64()];
            out_row[2 * (base + l) + 1] = [node[3][l].to_f64(), node[4][l].to_f64(), node[5][l].to_f64()];
        }
    }
}

/// Pass 2 for local cell row `t` of the block whose first cell row is `first` (`count` rows): its
/// normals into slot `t mod 3` of the ring `normals`; without `FORCES`, the block's own rows
/// (`t = 1..=count`) also add their stretching energy to `sums`, from the edges the normals need anyway.
#[inline(always)]
fn normal_row<T: Real, const L: usize, const FORCES: bool>(
    s: &Setup<T>,
    (first, count, t): (usize, usize, usize),
    (packed, seams): (&[T], &[[Seams<T, L>; 2]; 2]),
    normals: &mut [T],
    sums: &mut [Sums<L>],
) {
    let (pos_row, nrm_row) = (POSITION_PLANES * s.pos_width, NORMAL_PLANES * s.normal_width);
    // L_N is even, so cell row first − 1 + t (mod L_N) has the parity of first + 1 + t.
    let parity = (first + 1 + t) % 2;
    let kind = (parity == 0, &seams[usize::from(across_seam(s, first, t))]);
    let (lower, upper) = (&packed[t * pos_row..][..pos_row], &packed[(t + 1) * pos_row..][..pos_row]);
    let out_row = &mut normals[(t % 3) * nrm_row..][..nrm_row];
    if !FORCES && (1..=count).contains(&t) {
        normals_row::<T, L, true>(s, kind, lower, upper, out_row, s.rest[parity], sums);
    } else {
        normals_row::<T, L, false>(s, kind, lower, upper, out_row, s.rest[parity], sums);
    }
}

/// Whether cell row `first − 1 + t` (between packed rows t and t + 1 of the block whose first cell
/// row is `first`) reaches across the sheet's seam in y: cell rows −1 and L_N − 1.
fn across_seam<T>(s: &Setup<T>, first: usize, t: usize) -> bool {
    first + t == 0 || first + t == s.n_side
}

/// All three passes for the block of cell rows `rows`: with `FORCES`, forces on node rows `rows` into `out`
/// (their `L_N` nodes each; the first row still lacks the top corners of the cell row below), the
/// block's virial and, with `ENERGY`, its energy (else zero); without `FORCES`, only the energy
/// (`out` is not touched, the virial is zero; `ENERGY` is then implied).
/// The block packs node rows `rows.start − 1 ..= rows.end + 1` and
/// computes the normals of cell rows `rows.start − 1 ..= rows.end` itself (periodically), so blocks
/// are independent: the two extra normal rows are the price of a single parallel pass.
#[inline(always)]
fn evaluate_block<T: Real, const L: usize, const FORCES: bool, const ENERGY: bool>(
    s: &Setup<T>,
    positions: &[Vec3],
    rows: std::ops::Range<usize>,
    scratch: &mut BlockScratch<T, L>,
    out: &mut [Vec3],
) -> Option<Evaluation> {
    let l = s.n_side;
    let pos_row = POSITION_PLANES * s.pos_width;
    let nrm_row = NORMAL_PLANES * s.normal_width;
    let (first, count) = (rows.start, rows.len());
    // Local packed row t is node row first − 1 + t; local normal row t is cell row first − 1 + t.
    let (mut within, mut image) = (true, false);
    for (t, row) in scratch.packed.chunks_exact_mut(pos_row).take(count + 3).enumerate() {
        let j = (first + l + t - 1) % l;
        within &= pack_row(s, j, &positions[j * l..][..l], &mut scratch.raw, row, &mut image);
    }
    if !within {
        return None;
    }
    for lane in scratch.sums.iter_mut() {
        *lane = [[0.0; L]; SUMS];
    }
    let (packed, seams) = (&scratch.packed, &Seams::table(s));
    // Local normal row t is computed just before the cell row that first needs it and kept in slot
    // t mod 3 of a ring: three rows stay in L1 whatever the block's height.
    normal_row::<T, L, FORCES>(s, (first, count, 0), (packed, seams), &mut scratch.normals, &mut scratch.sums);
    normal_row::<T, L, FORCES>(s, (first, count, 1), (packed, seams), &mut scratch.normals, &mut scratch.sums);
    for t in 0..count {
        let j = first + t;
        normal_row::<T, L, FORCES>(s, (first, count, t + 2), (packed, seams), &mut scratch.normals, &mut scratch.sums);
        let (lower, upper) = (&packed[(t + 1) * pos_row..][..pos_row], &packed[(t + 2) * pos_row..][..pos_row]);
        let normals = &scratch.normals;
        let below = &normals[(t % 3) * nrm_row..][..nrm_row];
        let own = &normals[((t + 1) % 3) * nrm_row..][..nrm_row];
        let above = &normals[((t + 2) % 3) * nrm_row..][..nrm_row];
        let even_a = j % 2 == 0;
        let rest = s.rest[j % 2];
        let pa = CellCorners::<T, L>::new(s, lower, upper, 0);
        let pb = CellCorners::<T, L>::new(s, lower, upper, 1);
        let na = CellNormals::<T, L>::new(s, below, own, above, 0, even_a);
        let nb = CellNormals::<T, L>::new(s, below, own, above, 1, !even_a);
        if !FORCES {
            if even_a {
                cell_energies::<T, L, true>(s, na, &mut scratch.sums);
                cell_energies::<T, L, false>(s, nb, &mut scratch.sums);
            } else {
                cell_energies::<T, L, false>(s, na, &mut scratch.sums);
                cell_energies::<T, L, true>(s, nb, &mut scratch.sums);
            }
            continue;
        }
        let (ca, cb, sums) = (&mut scratch.corners_a, &mut scratch.corners_b, &mut scratch.sums);
        let [sa, sb] = &seams[usize::from(across_seam(s, first, t + 1))];
        if even_a {
            cell_forces::<T, L, true, ENERGY>(s, rest[0], (pa, sa), na, ca, sums);
            cell_forces::<T, L, false, ENERGY>(s, rest[1], (pb, sb), nb, cb, sums);
        } else {
            cell_forces::<T, L, false, ENERGY>(s, rest[0], (pa, sa), na, ca, sums);
            cell_forces::<T, L, true, ENERGY>(s, rest[1], (pb, sb), nb, cb, sums);
        }
        combine_row(s, &scratch.corners_a, &scratch.corners_b, &mut scratch.top, t == 0, &mut out[t * l..][..l]);
    }
    let mut total = Evaluation::default();
    for (c, group) in scratch.sums.iter().enumerate() {
        for l in 0..L.min(s.half.saturating_sub(c * L)) {
            total.stretching_energy += group[0][l];
            total.bending_energy += group[1][l];
            total.virial[0] += group[2][l];
            total.virial[1] += group[3][l];
            total.virial[2] += group[4][l];
        }
    }
    Some(total)
}

/// Copies of [`evaluate_block`] compiled for each instruction set.
mod compiled {
    use super::*;

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    pub(super) fn block_avx512<T: Real, const L: usize, const FORCES: bool, const ENERGY: bool>(
        s: &Setup<T>, positions: &[Vec3], rows: std::ops::Range<usize>, scratch: &mut BlockScratch<T, L>, out: &mut [Vec3],
    ) -> Option<Evaluation> {
        evaluate_block::<T, L, FORCES, ENERGY>(s, positions, rows, scratch, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) fn block_avx2<T: Real, const L: usize, const FORCES: bool, const ENERGY: bool>(
        s: &Setup<T>, positions: &[Vec3], rows: std::ops::Range<usize>, scratch: &mut BlockScratch<T, L>, out: &mut [Vec3],
    ) -> Option<Evaluation> {
        evaluate_block::<T, L, FORCES, ENERGY>(s, positions, rows, scratch, out)
    }
}

impl Isa {
    fn block<T: Real, const L: usize, const FORCES: bool, const ENERGY: bool>(
        self, s: &Setup<T>, positions: &[Vec3], rows: std::ops::Range<usize>, scratch: &mut BlockScratch<T, L>, out: &mut [Vec3],
    ) -> Option<Evaluation> {
        match self {
            // SAFETY: these variants are only constructed by `Isa::detect`, after
            // `is_x86_feature_detected!` confirmed the instruction set on this CPU. (Measured at
            // L_N = 96 on one core: AVX-512 51 M node-evaluations/s, AVX2 35 M, SSE2 baseline 12 M.)
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { compiled::block_avx512::<T, L, FORCES, ENERGY>(s, positions, rows, scratch, out) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { compiled::block_avx2::<T, L, FORCES, ENERGY>(s, positions, rows, scratch, out) },
            Isa::Portable => evaluate_block::<T, L, FORCES, ENERGY>(s, positions, rows, scratch, out),
        }
    }
}

/// Cell rows per block for `L_N` nodes per side: at least 8, and about 8 blocks (at most 9) per
/// sheet. A function of `L_N` alone, so partial sums do not depend on the thread count.
pub(super) fn block_rows(n_side: usize) -> usize {
    MIN_BLOCK_ROWS.max(n_side / 8)
}

/// Floating-point operations per node and packed row of pass 1 for a row that needs no image (all
/// of pucker's own), counted from the code: the site in x 2, `t` in x and y 2 (a row with a wrapped
/// node packs again: per axis the site 2, `t` 1, `k` 2, `u` 2, and in f64 `r − k L` 2).
/// Every add, subtract, multiply, divide, square root, rounding and negation of one lane counts 1
/// (comparisons and absolute values do not).
const FLOPS_PACK: f64 = 4.0;
/// Floating-point operations per cell for its edges: 3 separations in an E cell and 4 in an O
/// cell of 3 subtractions each (10.5 on average), and the nominal vectors (f32) or the seams'
/// box lengths (f64), 4 and 5 (15 in all).
const FLOPS_EDGES: f64 = 15.0;
/// Floating-point operations per cell of pass 2 (normals) besides the edges: 2 cross products of
/// 9, 2 squared norms of 5, 2 square roots, the shared reciprocal 2 multiplies and 1 division, 2
/// multiplies for the two `1/|N|`, 6 for `N/|N|`.
const FLOPS_NORMALS: f64 = 40.0;
/// Floating-point operations per cell of pass 3 (forces and virial) besides the edges: bonds 45
/// (3 squared lengths 15, 3 square roots, the shared reciprocal 2 + 1 division, the three `1/l`
/// 6, stretches 3, forces 15); the sums `M` 12; the bending forces of two triangles 84 (42 each);
/// corner sums 24; virial 55 (bonds 18 + 6, triangles 28 + 3); its three per-lane sums 3. The
/// energy terms of [`Evaluate::evaluate`] add 45 (the bonds' 9, three hinge energies 32, two sums 4).
const FLOPS_FORCES: f64 = 45.0 + 12.0 + 84.0 + 24.0 + 55.0 + 3.0;
/// Floating-point operations per node of the corner gather ([`combine_row`]): 9.
const FLOPS_GATHER: f64 = 9.0;

/// One parallel item of [`Kernel::forces_and_sums`]: block index, its scratch, its force rows, its partial
/// sums (`None`: a node beyond [`Setup::limit`]).
type BlockItem<'a, T, const L: usize> = (usize, ((&'a mut BlockScratch<T, L>, &'a mut [Vec3]), &'a mut Option<Evaluation>));

/// What [`super::ForceField`] asks of its kernel, whatever its type and lane count. All return
/// `None`, leaving `forces` unspecified, if a node is further from its lattice site than the
/// kernel supports ([`pack_row`]); the caller then evaluates by the reference loop.
pub(super) trait Evaluate: Send + Sync {
    /// Energy parts, forces (into `forces`) and virial; `energy` is left for the caller to total.
    fn evaluate(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> Option<Evaluation>;
    /// Forces (into `forces`) and virial alone, bit for bit those of [`Evaluate::evaluate`].
    fn forces(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> Option<[f64; 3]>;
    /// Energy parts alone (no forces, zero virial), bit for bit those of [`Evaluate::evaluate`].
    fn energy(&mut self, positions: &[Vec3], cell: &PeriodicBox) -> Option<Evaluation>;
    /// Floating-point operations of one [`Evaluate::forces`] per node, as executed.
    fn flops_per_node(&self) -> f64;
}

/// The kernel of this lattice in `compute`'s type, its lane groups `L` one register of this CPU's
/// widest instruction set: with AVX-512, 8 f64 or 16 f32 lanes; otherwise 4 f64 or 8 f32 (one
/// 256-bit register: groups of two spill on AVX2's sixteen registers). The lane count changes no
/// bit of a result: lane `m` of a row is column pair `m` whatever `L`, and the per-lane sums are
/// totalled in the order of `m`.
pub(super) fn for_cpu(lattice: &Lattice, compute: Compute) -> Box<dyn Evaluate> {
    match (compute, Isa::detect().register_bits() >= 512) {
        (Compute::F64, true) => Box::new(Kernel::<f64, 8>::new(lattice)),
        (Compute::F64, false) => Box::new(Kernel::<f64, 4>::new(lattice)),
        (Compute::F32, true) => Box::new(Kernel::<f32, 16>::new(lattice)),
        (Compute::F32, false) => Box::new(Kernel::<f32, 8>::new(lattice)),
    }
}

/// The structured evaluator of one lattice and its scratch (allocated once).
///
/// `T` is the type the kernel computes in and `L` its lanes per vector group: `Kernel<f64, L>`
/// (the default) or `Kernel<f32, L>` (`--compute f32`, positions relative to their lattice sites);
/// forces are returned and energies and virial summed in f64 either way.
pub(super) struct Kernel<T, const L: usize> {
    setup: Setup<T>,
    isa: Isa,
    block_rows: usize,
    blocks: Vec<BlockScratch<T, L>>,
    partials: Vec<Option<Evaluation>>,
}

impl<T: Real, const L: usize> Kernel<T, L> {
    /// A kernel for this lattice. Rest lengths are read from its bonds, which the lattice lists cell
    /// by cell (row-major) as bottom, left, diagonal.
    pub(super) fn new(lattice: &Lattice) -> Kernel<T, L> {
        let n_side = lattice.n_side();
        let half = n_side / 2;
        let chunks = half.div_ceil(L);
        let mut rest = [[[T::default(); 3]; 2]; 2];
        for (pj, by_column) in rest.iter_mut().enumerate() {
            for (pi, r) in by_column.iter_mut().enumerate() {
                for (q, value) in r.iter_mut().enumerate() {
                    *value = T::from_f64(lattice.bonds[3 * (pi + n_side * pj) + q].rest);
                }
            }
        }
        let setup = Setup {
            n_side,
            half,
            chunks,
            pos_width: chunks * L + 1,
            normal_width: chunks * L + 2,
            k: T::from_f64(lattice.params.k),
            kappa: T::from_f64(lattice.params.kappa),
            rest,
            len: [1.0; 2],
            inv_len: [1.0; 2],
            box_len: [T::default(); 2],
            site: [0.0; 2],
            nominal: [T::default(); 2],
            origin: [0.0; 2],
            limit: [0.0; 2],
        };
        let block_rows = block_rows(n_side);
        let n_blocks = n_side.div_ceil(block_rows);
        Kernel {
            setup,
            isa: Isa::detect(),
            block_rows,
            blocks: vec![BlockScratch::new(&setup, block_rows); n_blocks],
            partials: vec![None; n_blocks],
        }
    }

    /// The same kernel restricted to the instructions the crate is compiled for.
    #[cfg(test)]
    pub(super) fn portable(mut self) -> Kernel<T, L> {
        self.isa = Isa::Portable;
        self
    }

    /// The box and the lattice's origin of the next evaluation: node 0's position in x and y
    /// rounded to whole lattice vectors (zero for a sheet built at the origin, such as pucker's own).
    fn set_cell(&mut self, positions: &[Vec3], cell: &PeriodicBox) {
        let s = &mut self.setup;
        let n = s.n_side as f64;
        s.len = [cell.lx, cell.ly];
        s.inv_len = s.len.map(|len| 1.0 / len);
        s.box_len = [cell.lx, cell.ly].map(T::from_f64);
        s.site = [cell.lx / n, cell.ly / n];
        s.nominal = s.site.map(T::from_f64);
        s.origin = [0, 1].map(|a| s.site[a] * Real::round_ties_even(positions[0][a] / s.site[a]));
        s.limit = [cell.lx, cell.ly].map(|len| len * (0.25 - 0.5 / n));
    }

    /// The total of the blocks' partial sums, if every block was within reach.
    fn total(&self) -> Option<Evaluation> {
        self.partials.iter().try_fold(Evaluation::default(), |a, b| Some(a.accumulate((*b)?)))
    }
}

impl<T: Real, const L: usize> Kernel<T, L> {
    /// Passes 1–3 with forces, the energy terms only with `ENERGY` (else the energies are zero).
    fn forces_and_sums<const ENERGY: bool>(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> Option<Evaluation> {
        self.set_cell(positions, cell);
        let (s, isa, rows) = (self.setup, self.isa, self.block_rows);
        let l = s.n_side;
        let block = |(b, ((scratch, out), partial)): BlockItem<'_, T, L>| {
            *partial = isa.block::<T, L, true, ENERGY>(&s, positions, b * rows..((b + 1) * rows).min(l), scratch, out);
        };
        if l * l >= PARALLEL_NODES {
            self.blocks.par_iter_mut().zip(forces.par_chunks_mut(rows * l)).zip(self.partials.par_iter_mut())
                .enumerate().for_each(block);
        } else {
            self.blocks.iter_mut().zip(forces.chunks_mut(rows * l)).zip(self.partials.iter_mut())
                .enumerate().for_each(block);
        }
        let total = self.total()?;
        // Seams: the first node row of each block receives the top corners of the block below.
        let n_blocks = self.blocks.len();
        for b in 0..n_blocks {
            let below = &self.blocks[(b + n_blocks - 1) % n_blocks].top;
            let row = &mut forces[b * rows * l..][..l];
            for m in 0..s.half {
                let (group, lane) = (&below[m / L], m % L);
                for comp in 0..3 {
                    row[2 * m][comp] += group[comp][lane].to_f64();
                    row[2 * m + 1][comp] += group[3 + comp][lane].to_f64();
                }
            }
        }
        Some(total)
    }
}

impl<T: Real, const L: usize> Evaluate for Kernel<T, L> {
    fn evaluate(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> Option<Evaluation> {
        self.forces_and_sums::<true>(positions, cell, forces)
    }

    fn forces(&mut self, positions: &[Vec3], cell: &PeriodicBox, forces: &mut [Vec3]) -> Option<[f64; 3]> {
        self.forces_and_sums::<false>(positions, cell, forces).map(|total| total.virial)
    }

    /// Pass 3 and the gather once per cell, pass 2 for every block's cell rows plus the two it
    /// recomputes, pass 1 for its node rows plus the three it packs again.
    fn flops_per_node(&self) -> f64 {
        let l = self.setup.n_side;
        let rows = |extra: usize| -> f64 {
            let total: usize = (0..self.blocks.len()).map(|b| ((b + 1) * self.block_rows).min(l) - b * self.block_rows + extra).sum();
            total as f64 / l as f64
        };
        FLOPS_PACK * rows(3) + (FLOPS_EDGES + FLOPS_NORMALS) * rows(2) + FLOPS_EDGES + FLOPS_FORCES + FLOPS_GATHER
    }

    /// Passes 1 and 2 as in [`Evaluate::evaluate`] and pass 3 reduced to the energy terms, with the
    /// same blocks and summation order, so the energies are bit for bit the same.
    fn energy(&mut self, positions: &[Vec3], cell: &PeriodicBox) -> Option<Evaluation> {
        self.set_cell(positions, cell);
        let (s, isa, rows) = (self.setup, self.isa, self.block_rows);
        let l = s.n_side;
        let block = |(b, (scratch, partial)): (usize, (&mut BlockScratch<T, L>, &mut Option<Evaluation>))| {
            *partial = isa.block::<T, L, false, true>(&s, positions, b * rows..((b + 1) * rows).min(l), scratch, &mut []);
        };
        if l * l >= PARALLEL_NODES {
            self.blocks.par_iter_mut().zip(self.partials.par_iter_mut()).enumerate().for_each(block);
        } else {
            self.blocks.iter_mut().zip(self.partials.iter_mut()).enumerate().for_each(block);
        }
        self.total()
    }
}
