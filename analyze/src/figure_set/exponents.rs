//! The exponent table: fss/exponents.csv beside the 2D Ising values, drawn as a text table and
//! written as `exponents.md`.

use std::collections::BTreeMap;

use pucker::lattice::Layout;

use super::Planned;
use super::error::Result;
use super::fss::exponent_values;
use super::inputs::Inputs;
use super::labels::{fmt_pm, fmt_t};
use crate::figures::{Figure, Series, SeriesKey, TextTable};

/// Name of the table.
pub(super) const NAME: &str = "tableS_exponents";
/// The Markdown copy beside it.
pub(super) const MARKDOWN: &str = "exponents.md";

/// The exponents of exponents.csv: (column, row label, 2D Ising value).
const EXPONENTS: [(&str, &str, f64); 5] = [
    ("gamma_over_nu", "γ/ν", 7.0 / 4.0),
    ("alpha_over_nu", "α/ν (C_max = c0 + c1 L^(α/ν))", 0.0),
    ("beta_over_nu", "β/ν", 1.0 / 8.0),
    ("nu", "ν (shift fit T_c(L) = T_c(∞) + s L^(−1/ν))", 1.0),
    ("nu_hyperscaling", "ν = 1/(1 + (α/ν)/2) (hyperscaling)", 1.0),
];

/// Further rows without an Ising value: (column, row label).
const OTHERS: [(&str, &str); 3] = [
    ("c_max_log_slope", "c1 (C_max = c0 + c1 ln L)"),
    ("tc_shift", "T_c(∞), shift fit"),
    ("tc_crossings", "T_c(∞), Binder crossings combined"),
];

pub(super) fn table(inp: &Inputs, name: &str) -> Result<Planned> {
    let mut cols = vec!["layout"];
    let err_cols: Vec<String> = EXPONENTS.iter().map(|e| format!("{}_err", e.0)).collect();
    for (e, err) in EXPONENTS.iter().zip(&err_cols) {
        cols.push(e.0);
        cols.push(err);
    }
    let (t, idx) = match inp.exponents.need(&cols) {
        Ok(v) => v,
        Err(needs) => return Ok(Planned::skip(name, needs)),
    };
    // Per layout: its row of exponents.csv.
    let mut rows: BTreeMap<Layout, usize> = BTreeMap::new();
    for row in t.rows() {
        let layout = t.layout(row, idx[0])?;
        if let Some(first) = rows.insert(layout, row) {
            return Err(t.error(row, idx[0], format!("second row for this layout (first at line {})", t.line(first))));
        }
    }
    // A value ± error, or the fit's status (column `{name}_status`) where it failed.
    let cell = |row: usize, column: &str| -> Result<(String, f64, f64)> {
        let (Some(c), Some(ce)) = (t.col(column), t.col(&format!("{column}_err"))) else {
            return Ok(("—".into(), f64::NAN, f64::NAN));
        };
        let (v, e) = (t.num(row, c)?, t.err(row, ce)?);
        if v.is_finite() {
            return Ok((fmt_pm(v, e), v, e));
        }
        let status = t.col(&format!("{column}_status")).map(|s| t.field(row, s).to_string()).filter(|s| !s.is_empty());
        Ok((status.unwrap_or_else(|| "—".into()), v, e))
    };
    let mut header = vec!["exponent".to_string(), "2D Ising".to_string()];
    header.extend(rows.keys().map(|l| l.name().to_string()));
    let mut table = TextTable {
        name: name.to_string(),
        title: "Critical exponents beside the 2D Ising model".into(),
        note: "Finite-size-scaling fits (docs/model.md §7) from fss/exponents.csv, L = L_N/2; ± one jackknife standard error.".into(),
        header,
        rows: Vec::new(),
    };
    let mut data = Figure::new(name, table.title.clone(), "exponent (row of the table)", "value");
    let mut per_layout: BTreeMap<Layout, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for (e, label, ising) in EXPONENTS {
        let mut r = vec![label.to_string(), fmt_t(ising)];
        for (layout, &row) in &rows {
            let (text, v, err) = cell(row, e)?;
            r.push(text);
            let entry = per_layout.entry(*layout).or_default();
            entry.0.push(v);
            entry.1.push(err);
        }
        table.rows.push(r);
    }
    for (column, label) in OTHERS {
        if exponent_values(inp, column)?.is_empty() {
            continue;
        }
        let mut r = vec![label.to_string(), "—".to_string()];
        for &row in rows.values() {
            r.push(cell(row, column)?.0);
        }
        table.rows.push(r);
    }
    if let Some(c) = t.col("c_max_preferred") {
        let mut r = vec!["C_max form preferred".to_string(), "ln L".to_string()];
        r.extend(rows.values().map(|&row| Some(t.field(row, c)).filter(|s| !s.is_empty()).unwrap_or("—").to_string()));
        table.rows.push(r);
    }
    if let Some(c) = t.col("sizes") {
        let mut r = vec!["sizes L_N".to_string(), "—".to_string()];
        r.extend(rows.values().map(|&row| t.field(row, c).replace('|', ", ")));
        table.rows.push(r);
    }
    let x: Vec<f64> = (1..=EXPONENTS.len()).map(|k| k as f64).collect();
    for (layout, (v, e)) in per_layout {
        data.series.push(Series::points(layout.name(), x.clone(), v, e).with_key(SeriesKey::new("fit").layout(layout)));
    }
    data.series.push(Series::line("2D Ising", x, EXPONENTS.iter().map(|e| e.2).collect()).with_key(SeriesKey::new("ising")));
    data.needs = "values in fss/exponents.csv".into();
    Ok(Planned::Table { data, table })
}
