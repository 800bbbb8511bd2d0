//! The figure set of docs/model.md §8, drawn from the summary and finite-size-scaling tables of
//! `docs/summary-format.md` (written by `pucker-analyze summarize` and `fss`).
//!
//! [`render_all`] reads `SUMMARY_DIR` (and `FSS_DIR` when given), builds every figure of the static
//! table `FIGURES` that the data allows and draws each through [`crate::figures`], which writes
//! `NAME.svg` (or `NAME.png`), its data `NAME.csv` and the figure's description `NAME.json`. Every
//! table is read and checked before the first file is written, so a malformed value stops the run
//! with `file:line:column` and leaves the output directory as it was.
//!
//! A figure whose table or column is absent is returned as [`FigureOutcome::Skipped`] whose `needs`
//! names the table and column (stale files of that name are removed); it is never drawn empty. Empty
//! fields are missing values: such points are not drawn (they stay in the figure's CSV, empty).
//!
//! The list of figures with what each is drawn from is `docs/figures.md`, generated from the static table
//! `FIGURES` by [`figure_list`] (a test checks that the two agree).
//!
//! # Conventions
//! Series are ordered by layout (pristine, positive, negative), then L_N, then T; legend labels hold only
//! what varies between the series of a figure, the rest goes into the title. Every series carries its
//! layout, L_N, T and kind as columns of the figure's CSV; the points and lines of one (layout, L_N, T)
//! share a colour. The size axis of the finite-size-scaling figures is L_N, nodes per side (the fits
//! of docs/model.md §7 are in L = L_N/2, which changes only the amplitudes). Same inputs give the
//! same bytes.

mod error;
mod exponents;
mod fss;
mod inputs;
mod labels;
mod maps;
mod snapshots;
mod spectrum;
mod thermo;
mod traces;

use std::io;
use std::path::Path;

use pucker::lattice::Layout;

pub use error::FigureSetError;
use error::Result;
use inputs::Inputs;
use labels::{LAYOUTS, PUCKERED, has_finite};

use crate::figures::{Figure, FigureOutcome, ImageFormat, MapFigure, TextTable, render_figure, render_map, render_table};

/// How a figure of `FIGURES` is built, and for which layouts.
#[derive(Clone, Copy)]
enum Build {
    /// One figure for the whole set, named by its stem.
    Set(fn(&Inputs, &str) -> Result<Planned>),
    /// One figure per layout, named `{stem}_{layout}`.
    EachLayout(fn(&Inputs, &str, Layout) -> Result<Planned>),
    /// One figure per puckered layout (positive, negative), named `{stem}_{layout}`.
    EachPuckered(fn(&Inputs, &str, Layout) -> Result<Planned>),
}

/// One entry of the figure set.
struct FigureSpec {
    /// File stem (before the layout, for per-layout figures).
    stem: &'static str,
    /// The tables and columns it is drawn from.
    drawn_from: &'static str,
    /// What it shows.
    content: &'static str,
    /// Its builder.
    build: Build,
}

impl FigureSpec {
    /// The name pattern for docs: `stem`, `stem_{l}` (any layout) or `stem_{p}` (puckered).
    fn pattern(&self) -> String {
        match self.build {
            Build::Set(_) => self.stem.to_string(),
            Build::EachLayout(_) => format!("{}_{{l}}", self.stem),
            Build::EachPuckered(_) => format!("{}_{{p}}", self.stem),
        }
    }
}

/// Every figure, in the order they are drawn and listed.
static FIGURES: &[FigureSpec] = &[
    FigureSpec {
        stem: "fig1_relaxed_height",
        drawn_from: "`snapshots/` kind=relaxed_height, smallest L_N",
        content: "T = 0 height in a 9 × 9-node window around the dilation nearest the centre",
        build: Build::EachPuckered(maps::relaxed_window),
    },
    FigureSpec {
        stem: "fig1_afm_top_view",
        drawn_from: "`snapshots/` kind=relaxed_height, largest L_N",
        content: "the whole relaxed AFM ground state from above",
        build: Build::EachPuckered(maps::top_view),
    },
    FigureSpec {
        stem: "fig2_m2_vs_T",
        drawn_from: "`observables.csv` m2",
        content: "⟨m_st²⟩ ± err vs T of the puckered sheets, one series per (layout, L_N) (the pristine sheet has no Ising order)",
        build: Build::Set(thermo::m2),
    },
    FigureSpec {
        stem: "fig2_spins",
        drawn_from: "`snapshots/` kind=spin, latest step",
        content: "staggered spins s_ab(−1)^(a+b): one row of panels per L_N, one column per temperature (at most 4, spread over the range)",
        build: Build::EachPuckered(maps::spins),
    },
    FigureSpec {
        stem: "fig3_chi_prime_vs_T",
        drawn_from: "`observables.csv` chi_prime, `reweighted.csv`",
        content: "χ′ per size: points ± err and the reweighted curve in the same colour (gaps where not reliable)",
        build: Build::EachPuckered(thermo::chi_prime),
    },
    FigureSpec {
        stem: "fig3_heat_capacity_vs_T",
        drawn_from: "`observables.csv` heat_capacity, `reweighted.csv`",
        content: "C per size, as above",
        build: Build::EachPuckered(thermo::heat_capacity),
    },
    FigureSpec {
        stem: "fig3_snapshot_height",
        drawn_from: "`snapshots/` kind=height; T_c from `peaks.csv` (else the χ′ maximum)",
        content: "height map of the snapshot nearest T_c(L) of the largest size",
        build: Build::EachPuckered(maps::height_near_tc),
    },
    FigureSpec {
        stem: "fig3_snapshot_staggered",
        drawn_from: "`snapshots/` kind=spin; T_c as above",
        content: "staggered spin map of the snapshot nearest T_c(L) of the largest size",
        build: Build::EachPuckered(maps::spins_near_tc),
    },
    FigureSpec {
        stem: "fig4_area_vs_T",
        drawn_from: "`observables.csv` area_ratio",
        content: "⟨A⟩/A0 per layout, largest size of each",
        build: Build::Set(thermo::area),
    },
    FigureSpec {
        stem: "fig4_alpha_T",
        drawn_from: "`alpha_t.csv`, `theory_alpha_t.csv`",
        content: "α_T per layout and size, points joined by lines, the zero line (sign change) and the pristine theory line (docs/model.md §6); the title says how many runs each point's jackknife has",
        build: Build::Set(thermo::alpha),
    },
    FigureSpec {
        stem: "figS_equilibration_energy",
        drawn_from: "`traces.csv` energy_per_node",
        content: "E/N vs step at each temperature with random starts: the random-start trace (dashed) and the AFM-start trace at the nearest temperature, largest size of each layout",
        build: Build::Set(traces::energy),
    },
    FigureSpec {
        stem: "figS_equilibration_mst",
        drawn_from: "`traces.csv` m_st",
        content: "m_st vs step, as above",
        build: Build::Set(traces::m_st),
    },
    FigureSpec {
        stem: "figS_chi_vs_chi_prime",
        drawn_from: "`observables.csv` chi, chi_prime",
        content: "χ and χ′/(1 − 2/π) vs T, largest size (equal above T_c, docs/model.md §5)",
        build: Build::EachPuckered(thermo::chi_vs_chi_prime),
    },
    FigureSpec {
        stem: "figS_binder",
        drawn_from: "`observables.csv` binder, `reweighted.csv`",
        content: "U_L vs T per size",
        build: Build::EachPuckered(thermo::binder),
    },
    FigureSpec {
        stem: "figS_chi_prime_peak_fit",
        drawn_from: "`fss/fits.csv` chi_prime_max, `fss/exponents.csv`",
        content: "log-log χ′_max vs L_N with the fitted power law (γ/ν in the legend)",
        build: Build::Set(fss::chi_prime_peak),
    },
    FigureSpec {
        stem: "figS_heat_capacity_fit",
        drawn_from: "`fss/fits.csv` c_max, c_max_log",
        content: "C_max vs L_N (log axis) with both fits, c0 + c1 L^(α/ν) (α/ν in the legend) and c0 + c1 ln L",
        build: Build::Set(fss::heat_capacity_peak),
    },
    FigureSpec {
        stem: "figS_abs_m_fit",
        drawn_from: "`fss/fits.csv` abs_m_at_tc",
        content: "log-log ⟨|m_st|⟩(T_c(L)) vs L_N with its fit (β/ν)",
        build: Build::Set(fss::abs_m),
    },
    FigureSpec {
        stem: "figS_tc_fit",
        drawn_from: "`fss/fits.csv` tc_l, `fss/exponents.csv` tc_shift, tc_crossings",
        content: "T_c(L) vs L_N with the shift fit (ν) and T_c(∞) by each method, labelled",
        build: Build::Set(fss::tc),
    },
    FigureSpec {
        stem: "figS_height_spectrum_collapse",
        drawn_from: "`spectrum.csv` collapse, `harmonic_spectrum.csv`",
        content: "log-log collapse vs q/q_th, largest size, ≤ 6 temperatures spread over the range, the continuum harmonic line y = 1 and, in each temperature's colour, the harmonic phonon reference of the relaxed T = 0 state at fixed box (docs/model.md §5.5: the low-T limit, without box fluctuations or anharmonicity); puckered sheets without the Bragg bin |q| ≈ π/√2 of the buckling pattern",
        build: Build::EachLayout(spectrum::collapse),
    },
    FigureSpec {
        stem: "figS_phonon_bands",
        drawn_from: "`phonon_bands.csv`",
        content: "phonon bands ω_s(q) of the relaxed T = 0 state (12 branches of the 2 × 2 cell, docs/model.md §5.5) along Γ–X–M–Γ, thin lines at X and M; for the puckered sheets q is the screw-twisted Bloch vector (heights at q + (π/2, π/2))",
        build: Build::EachLayout(spectrum::bands),
    },
    FigureSpec {
        stem: exponents::NAME,
        drawn_from: "`fss/exponents.csv`",
        content: "table of γ/ν, α/ν, β/ν, ν, ν (hyperscaling), the ln L amplitude and T_c(∞) per layout ± err beside the 2D Ising values; the same table as `exponents.md`",
        build: Build::Set(exponents::table),
    },
];

/// The figure list of `docs/figures.md`: a Markdown table (name, drawn from, content) generated from
/// the static figure table, in drawing order; `{l}` stands for a layout, `{p}` for a puckered one.
pub fn figure_list() -> String {
    let mut md = String::from("| name | drawn from | content |\n|---|---|---|\n");
    for spec in FIGURES {
        md.push_str(&format!("| `{}` | {} | {} |\n", spec.pattern(), spec.drawn_from, spec.content));
    }
    md
}

/// A figure to draw, or the reason it cannot be.
enum Planned {
    /// A plot.
    Plot(Figure),
    /// One or more map panels.
    Map(MapFigure),
    /// A text table (drawn as a table; its numbers are the plot data `data`), and its Markdown.
    Table {
        /// The numbers, as a plot (written as the figure's data).
        data: Figure,
        /// The table drawn.
        table: TextTable,
    },
    /// Not drawable: what it needs.
    Skip {
        /// The figure's name.
        name: String,
        /// What is missing.
        needs: String,
    },
}

impl Planned {
    fn skip(name: impl Into<String>, needs: impl Into<String>) -> Self {
        Self::Skip { name: name.into(), needs: needs.into() }
    }

    /// A plot, or a skip naming `needs` when it has no series with a finite value.
    fn plot(mut fig: Figure, needs: impl Into<String>) -> Self {
        fig.needs = needs.into();
        if fig.series.iter().any(|s| has_finite(&s.y)) {
            Self::Plot(fig)
        } else {
            Self::Skip { name: fig.name, needs: fig.needs }
        }
    }
}

/// Unwraps a `Result<Result<T, needs>>`, returning a skip of `$name` on missing data.
macro_rules! need {
    ($e:expr, $name:expr) => {
        match $e? {
            Ok(v) => v,
            Err(needs) => return Ok(Planned::skip($name, needs)),
        }
    };
}
use need;

/// Every figure of `FIGURES` in order, expanded over layouts.
fn plan(inp: &Inputs) -> Result<Vec<Planned>> {
    let mut out = Vec::new();
    for spec in FIGURES {
        match spec.build {
            Build::Set(f) => out.push(f(inp, spec.stem)?),
            Build::EachLayout(f) => {
                for l in LAYOUTS {
                    out.push(f(inp, &format!("{}_{}", spec.stem, l.name()), l)?);
                }
            }
            Build::EachPuckered(f) => {
                for l in PUCKERED {
                    out.push(f(inp, &format!("{}_{}", spec.stem, l.name()), l)?);
                }
            }
        }
    }
    Ok(out)
}

/// Draws every figure of the static table `FIGURES` that the tables in `summary_dir` (and `fss_dir`, when given)
/// allow into `out_dir` (created if absent), as `format` images, in the order of the table.
///
/// Returns one outcome per figure: [`FigureOutcome::Written`], or [`FigureOutcome::Skipped`] naming
/// the missing table or column. Errors: an unreadable file, a malformed table (with file, line and
/// column), or a failed write; nothing is written when a table is malformed. Beside the exponent
/// table its Markdown copy `exponents.md` is written (removed when the table is skipped).
pub fn render_all(summary_dir: &Path, fss_dir: Option<&Path>, out_dir: &Path, format: ImageFormat) -> Result<Vec<FigureOutcome>> {
    let inputs = Inputs::load(summary_dir, fss_dir)?;
    let planned = plan(&inputs)?;
    std::fs::create_dir_all(out_dir).map_err(|e| FigureSetError::io(out_dir, e))?;
    let md_path = out_dir.join(exponents::MARKDOWN);
    let mut markdown = None;
    let mut outcomes = Vec::with_capacity(planned.len());
    for p in &planned {
        outcomes.push(match p {
            Planned::Plot(fig) => render_figure(fig, out_dir, format)?,
            Planned::Map(map) => render_map(map, out_dir, format)?,
            Planned::Table { data, table } => {
                let outcome = render_table(data, table, out_dir, format)?;
                if matches!(outcome, FigureOutcome::Written { .. }) {
                    markdown = Some(table.markdown());
                }
                outcome
            }
            Planned::Skip { name, needs } => {
                let mut empty = Figure::new(name.clone(), "", "", "");
                empty.needs = needs.clone();
                render_figure(&empty, out_dir, format)?
            }
        });
    }
    match markdown {
        Some(md) => crate::figures::write_atomic(&md_path, md.as_bytes())?,
        None => match std::fs::remove_file(&md_path) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(FigureSetError::io(&md_path, e)),
        },
    }
    Ok(outcomes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn docs_list_the_figures_of_the_spec_table() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/figures.md");
        let docs = std::fs::read_to_string(&path).unwrap();
        let list = figure_list();
        assert!(
            docs.contains(&list),
            "{} does not hold the figure list of figure_set::FIGURES; replace its table with:\n{list}",
            path.display()
        );
    }

    #[test]
    fn stems_are_unique() {
        for (i, a) in FIGURES.iter().enumerate() {
            assert!(FIGURES[..i].iter().all(|b| b.stem != a.stem), "{} twice", a.stem);
        }
    }
}
