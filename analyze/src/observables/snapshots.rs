//! Spin-map and height-map snapshots at requested steps (docs/model.md §8, figures 2–3).

use std::sync::Arc;
use super::{FrameView, ObservableError};
use pucker::geometry::PeriodicBox;
use pucker::lattice::Lattice;
use pucker::spins::{SpinSummary, assign_spins};

/// The maps of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Step of the frame.
    pub step: u64,
    /// Time of the frame, when recorded.
    pub time: Option<f64>,
    /// The frame's box.
    pub cell: PeriodicBox,
    /// Spins `s_ab ∈ {−1, 0, +1}` (0 is a tie), `L_N/2 × L_N/2`, index `a + (L_N/2)·b`.
    pub spins: Vec<i8>,
    /// Heights `h_j = z_j − mean z` (a0), `L_N × L_N`, index `i + L_N·j` (node order).
    pub heights: Vec<f64>,
    /// The spin summary of the frame (m_st, ties, h0).
    pub summary: SpinSummary,
}

impl Snapshot {
    /// Spins per side `L_N/2`.
    pub fn spins_per_side(&self) -> usize {
        self.spins.len().isqrt()
    }

    /// The staggered spin map `s_ab (−1)^(a+b)`, same index as `spins`: +1 everywhere for the
    /// checkerboard with `m_st = 1`.
    pub fn staggered_spins(&self) -> Vec<i8> {
        let half = self.spins_per_side();
        self.spins.iter().enumerate().map(|(n, &s)| if (n % half + n / half).is_multiple_of(2) { s } else { -s }).collect()
    }
}

/// Accumulator of snapshots at a set of steps. A step that occurs more than once in the stream is
/// taken the first time.
pub struct Snapshots {
    lattice: Arc<Lattice>,
    /// Requested steps, sorted, without repeats.
    requested: Vec<u64>,
    frames: u64,
    taken: Vec<Snapshot>,
}

impl Snapshots {
    /// Snapshots of frames of `lattice` at the given steps (any order, repeats ignored).
    pub fn new(lattice: impl Into<Arc<Lattice>>, steps: &[u64]) -> Snapshots {
        let lattice = lattice.into();
        let mut requested = steps.to_vec();
        requested.sort_unstable();
        requested.dedup();
        Snapshots { lattice, requested, frames: 0, taken: Vec::new() }
    }

    /// Take the frame's maps if its step was requested and not taken yet.
    pub fn feed(&mut self, frame: &FrameView<'_>) -> Result<(), ObservableError> {
        let index = self.frames;
        self.frames += 1;
        if self.requested.binary_search(&frame.step).is_err() || self.taken.iter().any(|s| s.step == frame.step) {
            return Ok(());
        }
        frame.check(self.lattice.n_nodes(), index)?;
        let mut spins = vec![0; self.lattice.spin_sites.len()];
        let summary = assign_spins(&self.lattice, frame.positions, frame.cell, &mut spins);
        let mean_z = super::mean_height(frame.positions);
        let heights = frame.positions.iter().map(|r| r[2] - mean_z).collect();
        self.taken.push(Snapshot { step: frame.step, time: frame.time, cell: *frame.cell, spins, heights, summary });
        Ok(())
    }

    /// The snapshots taken, in stream order, and the requested steps never seen.
    pub fn finish(self) -> SnapshotsResult {
        let missing_steps = self.requested.into_iter().filter(|s| !self.taken.iter().any(|t| t.step == *s)).collect();
        SnapshotsResult { snapshots: self.taken, missing_steps }
    }
}

/// What [`Snapshots::finish`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapshotsResult {
    /// Snapshots in stream order.
    pub snapshots: Vec<Snapshot>,
    /// Requested steps that no frame had, ascending.
    pub missing_steps: Vec<u64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use pucker::init::{InitialState, Rng, initial_positions};
    use pucker::lattice::{Layout, ModelParams};

    #[test]
    fn maps_at_requested_steps() {
        let lat = Lattice::new(ModelParams::paper(8, Layout::Negative)).expect("valid");
        let mut pos = initial_positions(&lat, InitialState::Afm, 0.0, &mut Rng::new(2));
        for r in &mut pos {
            r[2] += 3.0; // a lifted sheet: heights are relative to the frame's mean
        }
        let cell = PeriodicBox::new(8.0, 8.0);
        let mut snaps = Snapshots::new(lat.clone(), &[30, 10, 10, 99]);
        for step in [0, 10, 20, 30, 10] {
            let frame = FrameView { step, time: None, cell: &cell, positions: &pos, logged_energy: None };
            snaps.feed(&frame).expect("valid frame");
        }
        let res = snaps.finish();
        assert_eq!(res.snapshots.iter().map(|s| s.step).collect::<Vec<_>>(), vec![10, 30]);
        assert_eq!(res.missing_steps, vec![99]);
        let s = &res.snapshots[0];
        assert_eq!(s.spins.len(), 16);
        assert_eq!(s.spins_per_side(), 4);
        assert!(s.staggered_spins().iter().all(|&v| v == 1), "AFM checkerboard");
        assert_eq!(s.spins[0], 1);
        assert_eq!(s.spins[1], -1);
        // 16 of 64 nodes at ±0.45 cancel: the mean is 3, so h is the initial height exactly.
        for (n, h) in s.heights.iter().enumerate() {
            assert!((h - (pos[n][2] - 3.0)).abs() < 1e-13, "rounding of the mean");
        }
    }
}
