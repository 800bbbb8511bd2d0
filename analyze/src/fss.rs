//! `pucker-analyze fss`: finite-size scaling of the reweighted peaks (docs/model.md §7).
//!
//! With `L = L_I = L_N/2` spins per side: `χ′_max ∝ L^{γ/ν}`, `C_max ∝ L^{α/ν}` and
//! `⟨|m|⟩(T_c(L)) ∝ L^{−β/ν}` by weighted least squares in log-log; `T_c(L) = T_c(∞) + s L^{−1/ν}`
//! (equivalently `L = c0 |T_c(L) − T_c(∞)|^{−ν}`) by nonlinear least squares; `T_c(∞)` also from the
//! Binder crossing of the two largest sizes; `ν = 1/(1 + (α/ν)/2)` from hyperscaling in d = 2.
//! Errors are the fits' unscaled parameter errors from the jackknife errors of the peaks.

use std::path::Path;

use crate::csv::{Cell, CsvTable, write_table};
use crate::error::AnalyzeError;
use crate::stats::{Estimate, fit_power_law, fit_tc_scaling, nu_from_hyperscaling};
use crate::table::{ColumnKind, ColumnRef, TableSpec, col, write_parquet};

/// The exponent table as Parquet (`exponents.parquet`); Parquet columns are numeric, so the layout is
/// a code and the sizes are the smallest and largest L_N fitted.
pub const EXPONENTS_TABLE: TableSpec = TableSpec {
    name: "exponents",
    version: 1,
    columns: &[
        col("layout_code", ColumnKind::I64, "1", "0 pristine, 1 positive, 2 negative"),
        col("smallest_size", ColumnKind::U64, "1", "smallest L_N fitted"),
        col("largest_size", ColumnKind::U64, "1", "largest L_N fitted"),
        col("gamma_over_nu", ColumnKind::F64, "1", "γ/ν from χ'_max ∝ L^(γ/ν)"),
        col("gamma_over_nu_err", ColumnKind::F64, "1", "its error"),
        col("alpha_over_nu", ColumnKind::F64, "1", "α/ν from C_max ∝ L^(α/ν)"),
        col("alpha_over_nu_err", ColumnKind::F64, "1", "its error"),
        col("beta_over_nu", ColumnKind::F64, "1", "β/ν from ⟨|m|⟩(T_c(L)) ∝ L^(−β/ν)"),
        col("beta_over_nu_err", ColumnKind::F64, "1", "its error"),
        col("nu", ColumnKind::F64, "1", "ν from T_c(L) = T_c(∞) + s L^(−1/ν) (NaN below 4 sizes)"),
        col("nu_err", ColumnKind::F64, "1", "its error"),
        col("nu_hyperscaling", ColumnKind::F64, "1", "ν = 1/(1 + (α/ν)/2)"),
        col("nu_hyperscaling_err", ColumnKind::F64, "1", "its error"),
        col("tc_infinity", ColumnKind::F64, "temperature", "T_c(∞)"),
        col("tc_infinity_err", ColumnKind::F64, "temperature", "its error"),
    ],
};

/// 2D Ising exponents for comparison: γ/ν, α/ν, β/ν, ν.
pub const ISING_2D: [(&str, f64); 4] = [("gamma_over_nu", 1.75), ("alpha_over_nu", 0.0), ("beta_over_nu", 0.125), ("nu", 1.0)];

/// Options of `fss`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FssOptions {
    /// Sizes L_N entering the fits (empty: all).
    pub sizes: Vec<usize>,
    /// Drop this many of the smallest sizes (after `sizes`).
    pub exclude_smallest: usize,
}

/// One layout's exponents.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Exponents {
    /// Layout.
    pub layout: String,
    /// L_N values fitted.
    pub sizes: Vec<usize>,
    /// γ/ν.
    pub gamma_over_nu: f64,
    /// Its error.
    pub gamma_over_nu_err: f64,
    /// α/ν.
    pub alpha_over_nu: f64,
    /// Its error.
    pub alpha_over_nu_err: f64,
    /// β/ν.
    pub beta_over_nu: f64,
    /// Its error.
    pub beta_over_nu_err: f64,
    /// ν from the T_c(L) fit (NaN with fewer than 4 sizes).
    pub nu: f64,
    /// Its error.
    pub nu_err: f64,
    /// ν from hyperscaling with α/ν.
    pub nu_hyperscaling: f64,
    /// Its error.
    pub nu_hyperscaling_err: f64,
    /// T_c(∞): Binder crossing of the two largest sizes when available, else the T_c(L) fit.
    pub tc_infinity: f64,
    /// Its error.
    pub tc_infinity_err: f64,
}

struct Peak {
    layout: String,
    n_side: usize,
    q: [Estimate; 4], // tc_l, chi_prime_max, c_max, abs_m_at_tc
}

fn read_peaks(path: &Path) -> Result<Vec<Peak>, AnalyzeError> {
    let t = CsvTable::read(path).map_err(AnalyzeError::Data)?;
    let col = |n: &str| t.column(n).map_err(AnalyzeError::Data);
    let (lc, nc) = (col("layout")?, col("n_side")?);
    let names = ["tc_l", "chi_prime_max", "c_max", "abs_m_at_tc"];
    let cols: Vec<(usize, usize)> = names.iter().map(|n| Ok((col(n)?, col(&format!("{n}_err"))?))).collect::<Result<_, AnalyzeError>>()?;
    let mut out = Vec::new();
    for r in 0..t.rows.len() {
        let n_side = t.rows[r][nc].parse().map_err(|_| AnalyzeError::Data(format!("{}: line {}: bad n_side", t.path, r + 2)))?;
        let mut q = [Estimate { value: f64::NAN, error: f64::NAN }; 4];
        for (k, &(v, e)) in cols.iter().enumerate() {
            q[k] = Estimate { value: t.float(r, v).map_err(AnalyzeError::Data)?.unwrap_or(f64::NAN), error: t.float(r, e).map_err(AnalyzeError::Data)?.unwrap_or(f64::NAN) };
        }
        out.push(Peak { layout: t.rows[r][lc].clone(), n_side, q });
    }
    Ok(out)
}

/// Fit every layout of `summary_dir/peaks.csv` and write the exponent table and fit curves to `out`.
pub fn fss(summary_dir: &Path, out: &Path, opts: &FssOptions) -> Result<Vec<Exponents>, AnalyzeError> {
    let peaks = read_peaks(&summary_dir.join("peaks.csv"))?;
    let crossings = CsvTable::read(&summary_dir.join("crossings.csv")).ok();
    let _lock = crate::lock::lock_output(out)?;
    let mut layouts: Vec<String> = peaks.iter().map(|p| p.layout.clone()).collect();
    layouts.sort();
    layouts.dedup();
    let (mut results, mut fit_rows) = (Vec::new(), Vec::new());
    for layout in layouts {
        let mut sel: Vec<&Peak> = peaks.iter().filter(|p| p.layout == layout && (opts.sizes.is_empty() || opts.sizes.contains(&p.n_side))).collect();
        sel.sort_by_key(|p| p.n_side);
        let sel: Vec<&Peak> = sel.into_iter().skip(opts.exclude_smallest).collect();
        if sel.len() < 2 {
            return Err(AnalyzeError::Data(format!("fss: layout {layout} has {} sizes with peaks after the selection; power laws need at least 2", sel.len())));
        }
        let l: Vec<f64> = sel.iter().map(|p| p.n_side as f64 / 2.0).collect();
        let series = |k: usize| -> (Vec<f64>, Vec<f64>) { sel.iter().map(|p| (p.q[k].value, p.q[k].error.max(1e-12 * p.q[k].value.abs()))).unzip() };
        let fit = |k: usize| {
            let (y, s) = series(k);
            fit_power_law(&l, &y, &s)
        };
        let (g, a, b) = (fit(1)?, fit(2)?, fit(3)?);
        for (k, name, f) in [(1, "chi_prime_max", &g), (2, "c_max", &a), (3, "abs_m_at_tc", &b)] {
            for (p, &li) in sel.iter().zip(&l) {
                fit_rows.push(vec![layout.as_str().into(), p.n_side.into(), name.into(), p.q[k].value.into(), p.q[k].error.into(), (f.amplitude * li.powf(f.exponent)).into()]);
            }
        }
        let (tc, tc_err) = series(0);
        let tc_fit = (sel.len() >= 4).then(|| fit_tc_scaling(&l, &tc, &tc_err)).transpose()?;
        for (p, &li) in sel.iter().zip(&l) {
            let fitted = tc_fit.as_ref().map(|f| f.tc_infinity.value + f.s.value * li.powf(-1.0 / f.nu.value));
            fit_rows.push(vec![layout.as_str().into(), p.n_side.into(), "tc_l".into(), p.q[0].value.into(), p.q[0].error.into(), fitted.into()]);
        }
        let hyper = nu_from_hyperscaling(Estimate { value: a.exponent, error: a.exponent_err })?;
        // T_c(∞) from the Binder crossing of the two largest selected sizes, if summarize found it.
        let (n1, n2) = (sel[sel.len() - 2].n_side.to_string(), sel[sel.len() - 1].n_side.to_string());
        let crossing = crossings.as_ref().and_then(|t| {
            let (lc, c1, c2, tc, te) = (t.column("layout").ok()?, t.column("n_side_1").ok()?, t.column("n_side_2").ok()?, t.column("temperature").ok()?, t.column("temperature_err").ok()?);
            let r = (0..t.rows.len()).find(|&r| t.rows[r][lc] == layout && t.rows[r][c1] == n1 && t.rows[r][c2] == n2)?;
            Some((t.float(r, tc).ok()??, t.float(r, te).ok()??))
        });
        let (tc_inf, tc_inf_err) = crossing.or_else(|| tc_fit.as_ref().map(|f| (f.tc_infinity.value, f.tc_infinity.error))).unwrap_or((f64::NAN, f64::NAN));
        results.push(Exponents {
            layout: layout.clone(),
            sizes: sel.iter().map(|p| p.n_side).collect(),
            gamma_over_nu: g.exponent,
            gamma_over_nu_err: g.exponent_err,
            alpha_over_nu: a.exponent,
            alpha_over_nu_err: a.exponent_err,
            beta_over_nu: -b.exponent,
            beta_over_nu_err: b.exponent_err,
            nu: tc_fit.as_ref().map_or(f64::NAN, |f| f.nu.value),
            nu_err: tc_fit.as_ref().map_or(f64::NAN, |f| f.nu.error),
            nu_hyperscaling: hyper.value,
            nu_hyperscaling_err: hyper.error,
            tc_infinity: tc_inf,
            tc_infinity_err: tc_inf_err,
        });
    }
    let header = ["layout", "sizes", "gamma_over_nu", "gamma_over_nu_err", "alpha_over_nu", "alpha_over_nu_err", "beta_over_nu", "beta_over_nu_err",
        "nu", "nu_err", "nu_hyperscaling", "nu_hyperscaling_err", "tc_infinity", "tc_infinity_err"];
    let rows: Vec<Vec<Cell>> = results.iter().map(|e| vec![
        e.layout.as_str().into(), e.sizes.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(" ").into(),
        e.gamma_over_nu.into(), e.gamma_over_nu_err.into(), e.alpha_over_nu.into(), e.alpha_over_nu_err.into(), e.beta_over_nu.into(), e.beta_over_nu_err.into(),
        e.nu.into(), e.nu_err.into(), e.nu_hyperscaling.into(), e.nu_hyperscaling_err.into(), e.tc_infinity.into(), e.tc_infinity_err.into(),
    ]).collect();
    write_table(&out.join("exponents.csv"), &header, &rows)?;
    let code: Vec<i64> = results.iter().map(|e| match e.layout.as_str() { "pristine" => 0, "positive" => 1, _ => 2 }).collect();
    let smallest: Vec<u64> = results.iter().map(|e| e.sizes.first().copied().unwrap_or(0) as u64).collect();
    let largest: Vec<u64> = results.iter().map(|e| e.sizes.last().copied().unwrap_or(0) as u64).collect();
    let f = |g: fn(&Exponents) -> f64| results.iter().map(g).collect::<Vec<f64>>();
    let cols = [f(|e| e.gamma_over_nu), f(|e| e.gamma_over_nu_err), f(|e| e.alpha_over_nu), f(|e| e.alpha_over_nu_err), f(|e| e.beta_over_nu), f(|e| e.beta_over_nu_err),
        f(|e| e.nu), f(|e| e.nu_err), f(|e| e.nu_hyperscaling), f(|e| e.nu_hyperscaling_err), f(|e| e.tc_infinity), f(|e| e.tc_infinity_err)];
    let mut refs = vec![ColumnRef::I64(&code), ColumnRef::U64(&smallest), ColumnRef::U64(&largest)];
    refs.extend(cols.iter().map(|c| ColumnRef::F64(c)));
    write_parquet(&out.join("exponents.parquet"), &EXPONENTS_TABLE, &refs)?;
    let json = serde_json::json!({ "exponents": results, "ising_2d": ISING_2D.iter().map(|(k, v)| (k.to_string(), *v)).collect::<std::collections::BTreeMap<_, _>>() });
    let text = serde_json::to_string_pretty(&json).unwrap_or_default() + "\n";
    crate::table::write_bytes_atomic(&out.join("exponents.json"), text.as_bytes())?;
    write_table(&out.join("fits.csv"), &["layout", "n_side", "quantity", "value", "value_err", "fit_value"], &fit_rows)?;
    Ok(results)
}
