//! Axis labels in the paper's notation (docs/model.md §5, §8), written in the label markup of
//! [`figures`](super) (`_{..}` subscript, `^{..}` superscript). Rendered and checked with DejaVu Sans,
//! which covers every character used here (⟨ ⟩ χ ′ α κ ² ⁴ −).

/// Temperature, `T` (k_B = 1 units of docs/model.md).
pub const TEMPERATURE: &str = "T";
/// Mean squared staggered magnetisation, `⟨m_st²⟩`.
pub const M_ST_SQ: &str = "⟨m_{st}²⟩";
/// Mean absolute staggered magnetisation, `⟨|m_st|⟩`.
pub const M_ST_ABS: &str = "⟨|m_{st}|⟩";
/// Staggered susceptibility `χ = (N_I/T)(⟨m²⟩ − ⟨m⟩²)`.
pub const CHI: &str = "χ";
/// Susceptibility `χ′ = (N_I/T)(⟨m²⟩ − ⟨|m|⟩²)` (prime U+2032).
pub const CHI_PRIME: &str = "χ′";
/// Specific heat per node, `C`.
pub const SPECIFIC_HEAT: &str = "C";
/// Binder cumulant, `U_L`.
pub const BINDER: &str = "U_{L}";
/// Projected area over its T = 0 value, `⟨A⟩/A_0`.
pub const AREA_RATIO: &str = "⟨A⟩/A_{0}";
/// Coefficient of thermal expansion, `α_T`.
pub const ALPHA_T: &str = "α_{T}";
/// Wave number over the thermal one, `q/q_th`.
pub const Q_OVER_Q_TH: &str = "q/q_{th}";
/// Collapsed height spectrum, `⟨|h(q)|²⟩ A κ q⁴/(k_B T)`.
pub const HEIGHT_SPECTRUM_COLLAPSE: &str = "⟨|h(q)|²⟩ A κ q⁴/(k_{B}T)";
/// Total potential energy, `E`.
pub const ENERGY: &str = "E";
/// Monte Carlo / MD step.
pub const STEP: &str = "step";
/// Staggered magnetisation, `m_st`.
pub const M_ST: &str = "m_{st}";
/// Linear size `L` (spins per side).
pub const SIZE: &str = "L";
/// Distance along the band path Γ–X–M–Γ, in radians per lattice spacing.
pub const BAND_PATH: &str = "path Γ–X–M–Γ (rad/a; X at π/2, M at π)";
/// Phonon frequency `ω` (units of √(κ̂/(m a0²))).
pub const OMEGA: &str = "ω";
