use pucker::energy::ForceField;
use pucker::geometry::PeriodicBox;
use pucker::init::Rng;
use pucker::lattice::{Lattice, Layout, ModelParams};
use pucker_simulate::md::*;
fn main() {
    for dt in [0.005, 0.0025, 0.00125] {
        for (ens, cpl) in [(Ensemble::Npt, Coupling::Coupled), (Ensemble::Npt, Coupling::Independent)] {
            let n = 12; let t = 0.01;
            let ff = ForceField::new(Lattice::new(ModelParams::paper(n, Layout::Pristine)).unwrap());
            let pos = ff.lattice().reference_positions();
            let v = maxwell_boltzmann(pos.len(), t, &mut Rng::new(5));
            let mut s = State::new(pos, v, PeriodicBox::new(12.0, 12.0), 3);
            let set = IntegratorSettings { ensemble: ens, dt, temperature: t, tau: 0.2, tau_p: 1.0, pressure: 0.0, coupling: cpl, chain_length: 3 };
            let mut md = Integrator::new(set, ff, &s);
            let c0 = md.thermo(&s).conserved;
            let steps = (300.0 / dt) as usize;
            let mut worst: f64 = 0.0;
            for _ in 0..steps { md.step(&mut s); worst = worst.max((md.thermo(&s).conserved - c0).abs()); }
            println!("dt {dt} {cpl:?}: max|dH| {worst:e} final {:e} area {}", md.thermo(&s).conserved - c0, s.cell.area());
        }
    }
}
