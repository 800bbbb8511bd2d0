//! The per-frame series: spins, staggered magnetization, energy and projected area of every frame.

use super::{CheckedFrame, FrameView, ObservableError};
use pucker::energy::{Compute, ForceField};
use pucker::lattice::Lattice;
use pucker::spins::assign_spins;
use std::sync::Arc;

/// Where the `energy` column comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EnergySource {
    /// The total potential energy logged in the file. A frame without one is an error
    /// ([`ObservableError::EnergyNotLogged`]): a column is never a mix of logged and recomputed
    /// values.
    Logged,
    /// Recomputed from the positions with the model's [`ForceField`] (docs/model.md §2), by its
    /// energy-only path ([`ForceField::energy`]: no forces, no virial).
    Recomputed,
    /// No energies (`reduce --energy none`): the `energy` column is NaN in every row, and what
    /// needs energies (heat capacity, reweighting) is not computed downstream.
    None,
    /// Both: the logged value is stored, and every frame must have one that agrees with the
    /// recomputed energy, `|E_logged − E_recomputed| ≤ tolerance · max(|E_recomputed|, 1)` (the
    /// tolerance is relative, absolute below one energy unit).
    CrossCheck {
        /// Relative tolerance of the check.
        tolerance: f64,
    },
}

impl EnergySource {
    /// Name used in the run metadata: `logged`, `recomputed`, `cross-check` or `none`.
    pub fn name(self) -> &'static str {
        match self {
            EnergySource::None => "none",
            EnergySource::Logged => "logged",
            EnergySource::Recomputed => "recomputed",
            EnergySource::CrossCheck { .. } => "cross-check",
        }
    }

    /// Whether energies are recomputed from the positions (`recomputed`, `cross-check`).
    pub fn recomputes(self) -> bool {
        matches!(self, EnergySource::Recomputed | EnergySource::CrossCheck { .. })
    }

    /// The cross-check tolerance, if any.
    pub fn tolerance(self) -> Option<f64> {
        match self {
            EnergySource::CrossCheck { tolerance } => Some(tolerance),
            _ => None,
        }
    }
}

/// The frames table: one entry per frame in every column, in the order the frames were fed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FramesTable {
    /// Simulation step.
    pub step: Vec<u64>,
    /// Simulation time, where the file records it.
    pub time: Vec<Option<f64>>,
    /// Staggered magnetization per spin `m_st = (1/N_I) Σ s_ab (−1)^(a+b)`.
    pub m_st: Vec<f64>,
    /// `|m_st|`.
    pub abs_m_st: Vec<f64>,
    /// Uniform magnetization per spin `(1/N_I) Σ s_ab`.
    pub m_uniform: Vec<f64>,
    /// Total potential energy E (energy units; source in the run metadata).
    pub energy: Vec<f64>,
    /// Projected area `A = Lx·Ly` (a0²).
    pub area: Vec<f64>,
    /// Spin sites with zero displacement from their local plane (spin 0).
    pub ties: Vec<u64>,
    /// Buckling amplitude `h0`: mean `|(r_site − c)·n̂|` over the spin sites (a0).
    pub h0: Vec<f64>,
}

impl FramesTable {
    /// Number of frames (rows).
    pub fn len(&self) -> usize {
        self.step.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.step.is_empty()
    }

    /// Number of frames with at least one tie.
    pub fn tie_frames(&self) -> u64 {
        self.ties.iter().filter(|&&t| t > 0).count() as u64
    }
}

/// One row of the frames table (see [`FramesTable`] for the columns).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameRow {
    /// Simulation step.
    pub step: u64,
    /// Simulation time, where the file records it.
    pub time: Option<f64>,
    /// Staggered magnetization per spin.
    pub m_st: f64,
    /// Uniform magnetization per spin.
    pub m_uniform: f64,
    /// Total potential energy.
    pub energy: f64,
    /// Projected area `Lx·Ly`.
    pub area: f64,
    /// Spin sites with spin 0.
    pub ties: u64,
    /// Buckling amplitude.
    pub h0: f64,
}

impl FramesTable {
    /// Append one row.
    pub fn push(&mut self, row: &FrameRow) {
        self.step.push(row.step);
        self.time.push(row.time);
        self.m_st.push(row.m_st);
        self.abs_m_st.push(row.m_st.abs());
        self.m_uniform.push(row.m_uniform);
        self.energy.push(row.energy);
        self.area.push(row.area);
        self.ties.push(row.ties);
        self.h0.push(row.h0);
    }
}

/// The measurement of one frame's row, with its scratch (a force field when energies are
/// recomputed, the spin buffer). Rows depend on the frame alone, so any number of meters may
/// measure the frames of one stream in any order.
///
/// Per frame: spins by the local-plane rule ([`pucker::spins::SPIN_RULE`]) giving `m_st`,
/// `m_uniform`, the tie count and `h0`; the projected area `Lx·Ly`; the energy per
/// [`EnergySource`].
pub struct FrameMeter {
    lattice: Arc<Lattice>,
    source: EnergySource,
    /// Evaluator, present when the source recomputes energies.
    field: Option<ForceField>,
    spins: Vec<i8>,
}

impl FrameMeter {
    /// A meter for frames of `lattice` (shared by the meters of one stream), with energies from
    /// `source`, recomputed (where the source does) by the force kernel of precision `compute`.
    pub fn new(lattice: Arc<Lattice>, source: EnergySource, compute: Compute) -> FrameMeter {
        let field = source.recomputes().then(|| ForceField::with_compute(Arc::clone(&lattice), compute));
        let spins = vec![0; lattice.spin_sites.len()];
        FrameMeter { lattice, source, field, spins }
    }

    /// The row of one checked frame.
    pub fn measure(&mut self, checked: &CheckedFrame<'_>) -> Result<FrameRow, ObservableError> {
        let (frame, index) = (checked.view(), checked.index());
        let logged = match frame.logged_energy {
            Some(value) if !value.is_finite() => {
                return Err(ObservableError::NonFiniteEnergy { frame: index, step: frame.step, value });
            }
            other => other,
        };
        let mut recompute = || {
            let field = self.field.as_mut().expect("a recomputing source owns a force field");
            field.energy(frame.positions, frame.cell)
        };
        let not_logged = ObservableError::EnergyNotLogged { frame: index, step: frame.step };
        let energy = match self.source {
            EnergySource::None => f64::NAN,
            EnergySource::Logged => logged.ok_or(not_logged)?,
            EnergySource::Recomputed => recompute(),
            EnergySource::CrossCheck { tolerance } => {
                let logged = logged.ok_or(not_logged)?;
                let recomputed = recompute();
                let within = (logged - recomputed).abs() <= tolerance * recomputed.abs().max(1.0);
                // `within` is false for a NaN recomputed energy, so that fails the check too.
                if !within {
                    return Err(ObservableError::EnergyMismatch {
                        frame: index,
                        step: frame.step,
                        logged,
                        recomputed,
                        tolerance,
                    });
                }
                logged
            }
        };
        let summary = assign_spins(&self.lattice, frame.positions, frame.cell, &mut self.spins);
        Ok(FrameRow {
            step: frame.step,
            time: frame.time,
            m_st: summary.staggered_magnetization,
            m_uniform: summary.magnetization,
            energy,
            area: frame.cell.area(),
            ties: summary.ties as u64,
            h0: summary.mean_abs_displacement,
        })
    }
}

/// Accumulator of the frames table: a [`FrameMeter`] and the rows it measured, in feeding order.
pub struct FrameSeries {
    meter: FrameMeter,
    table: FramesTable,
}

impl FrameSeries {
    /// A series for frames of `lattice`, with energies from `source` (recomputed in f64).
    pub fn new(lattice: Lattice, source: EnergySource) -> FrameSeries {
        FrameSeries { meter: FrameMeter::new(Arc::new(lattice), source, Compute::F64), table: FramesTable::default() }
    }

    /// Reduce one frame into one row.
    pub fn feed(&mut self, frame: &FrameView<'_>) -> Result<(), ObservableError> {
        let checked = frame.checked(self.meter.lattice.n_nodes(), self.table.len() as u64)?;
        let row = self.meter.measure(&checked)?;
        self.table.push(&row);
        Ok(())
    }

    /// Frames fed so far.
    pub fn frames(&self) -> usize {
        self.table.len()
    }

    /// The energy source this series was configured with.
    pub fn energy_source(&self) -> EnergySource {
        self.meter.source
    }

    /// The frames table.
    pub fn finish(self) -> FramesTable {
        self.table
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pucker::geometry::{PeriodicBox, Vec3};
    use pucker::init::{InitialState, Rng, initial_positions};
    use pucker::lattice::{Layout, ModelParams};

    fn frame<'a>(step: u64, cell: &'a PeriodicBox, pos: &'a [Vec3], logged: Option<f64>) -> FrameView<'a> {
        FrameView { step, time: Some(step as f64 * 1e-3), cell, positions: pos, logged_energy: logged }
    }

    #[test]
    fn recomputed_energy_is_the_force_field_energy() {
        let lat = Lattice::new(ModelParams::paper(12, Layout::Negative)).expect("valid");
        let mut rng = Rng::new(11);
        let cell = PeriodicBox::new(12.3, 11.9);
        let mut series = FrameSeries::new(lat.clone(), EnergySource::Recomputed);
        let mut field = ForceField::new(lat.clone());
        let mut forces = vec![[0.0; 3]; lat.n_nodes()];
        let mut expected = Vec::new();
        for step in 0..3 {
            let pos = initial_positions(&lat, InitialState::Random, 0.05, &mut rng);
            expected.push(field.evaluate(&pos, &cell, &mut forces).energy);
            series.feed(&frame(step, &cell, &pos, None)).expect("valid frame");
        }
        let table = series.finish();
        // Same evaluator, same input: bitwise equal.
        assert_eq!(table.energy, expected);
        assert!(expected.iter().all(|&e| e > 0.0));
        assert_eq!(table.area, vec![12.3 * 11.9; 3]);
        assert_eq!(table.time[2], Some(2e-3));
    }

    #[test]
    fn afm_state_row() {
        let lat = Lattice::new(ModelParams::paper(8, Layout::Positive)).expect("valid");
        let pos = initial_positions(&lat, InitialState::Afm, 0.0, &mut Rng::new(1));
        let cell = PeriodicBox::new(8.0, 8.0);
        let mut series = FrameSeries::new(lat, EnergySource::Logged);
        series.feed(&frame(5, &cell, &pos, Some(-3.5))).expect("valid frame");
        let t = series.finish();
        assert_eq!((t.m_st[0], t.abs_m_st[0], t.m_uniform[0], t.ties[0]), (1.0, 1.0, 0.0, 0));
        assert_eq!(t.energy[0], -3.5, "the logged energy is stored as is");
        // Flat neighbours, sites at ±0.45: the displacement from the local plane is 0.45 exactly.
        assert!((t.h0[0] - 0.45).abs() < 1e-15);
        assert_eq!(t.tie_frames(), 0);
    }

    #[test]
    fn ties_are_counted_per_frame() {
        let lat = Lattice::new(ModelParams::paper(8, Layout::Positive)).expect("valid");
        let flat = lat.reference_positions();
        let afm = initial_positions(&lat, InitialState::Afm, 0.0, &mut Rng::new(1));
        let cell = PeriodicBox::new(8.0, 8.0);
        let mut series = FrameSeries::new(lat, EnergySource::Recomputed);
        for (step, pos) in [&flat, &afm, &flat].into_iter().enumerate() {
            series.feed(&frame(step as u64, &cell, pos, None)).expect("valid frame");
        }
        let t = series.finish();
        assert_eq!(t.ties, vec![16, 0, 16]);
        assert_eq!(t.tie_frames(), 2);
    }

    #[test]
    fn cross_check_accepts_agreement_and_names_the_mismatch() {
        let lat = Lattice::new(ModelParams::paper(8, Layout::Positive)).expect("valid");
        let pos = initial_positions(&lat, InitialState::Afm, 0.02, &mut Rng::new(3));
        let cell = PeriodicBox::new(8.4, 8.4);
        let e = ForceField::new(lat.clone()).evaluate(&pos, &cell, &mut vec![[0.0; 3]; 64]).energy;
        let mut series = FrameSeries::new(lat.clone(), EnergySource::CrossCheck { tolerance: 1e-6 });
        series.feed(&frame(0, &cell, &pos, Some(e * (1.0 + 5e-7)))).expect("within tolerance");
        let err = series.feed(&frame(1000, &cell, &pos, Some(e * (1.0 + 2e-6)))).expect_err("beyond tolerance");
        assert!(matches!(err, ObservableError::EnergyMismatch { frame: 1, step: 1000, .. }), "{err}");
        let err = series.feed(&frame(2000, &cell, &pos, None)).expect_err("no logged energy");
        assert_eq!(err.to_string(), "frame 1 (step 2000): no logged energy (use the recomputed energy source)");
        let mut logged = FrameSeries::new(lat, EnergySource::Logged);
        let err = logged.feed(&frame(9, &cell, &pos, Some(f64::NAN))).expect_err("NaN energy");
        assert_eq!(err.to_string(), "frame 0 (step 9): logged energy NaN is not finite");
    }
}
