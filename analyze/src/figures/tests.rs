//! Tests of the figure layer: determinism, CSV round trip, diff tolerances, skips, maps.

use std::path::Path;

use super::*;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temporary directory")
}

fn render_figure_svg(fig: &Figure, dir: &Path) -> Result<FigureOutcome, FigureError> {
    render_figure(fig, dir, ImageFormat::Svg)
}

fn render_map_svg(map: &MapFigure, dir: &Path) -> Result<FigureOutcome, FigureError> {
    render_map(map, dir, ImageFormat::Svg)
}

/// A one-panel map figure.
fn one_panel(name: &str, title: &str, kind: MapKind, panel: MapPanel) -> MapFigure {
    MapFigure {
        name: name.into(),
        title: title.into(),
        x_label: "x".into(),
        y_label: "y".into(),
        kind,
        columns: 1,
        panels: vec![panel],
        needs: String::new(),
    }
}

/// χ′(T) for two sizes with error bars, plus a theory line: a stand-in for a summary-table figure.
fn chi_figure() -> Figure {
    let t: Vec<f64> = (0..12).map(|i| 0.1 + 0.02 * f64::from(i)).collect();
    let peak = |l: f64, t: f64| l.powf(1.75) / (1.0 + (l * (t - 0.21)).powi(2));
    let mut fig = Figure::new(
        "chi_prime",
        "χ′ vs T",
        notation::TEMPERATURE,
        notation::CHI_PRIME,
    );
    fig.y_scale = Scale::Log;
    for l in [8.0, 16.0] {
        let y: Vec<f64> = t.iter().map(|&t| peak(l, t)).collect();
        let e = y.iter().map(|y| 0.05 * y).collect();
        fig.series
            .push(Series::points(format!("L = {l}"), t.clone(), y, e));
    }
    let tt: Vec<f64> = (0..50).map(|i| 0.1 + 0.0045 * f64::from(i)).collect();
    fig.series.push(Series::line(
        "theory, c = 1",
        tt.clone(),
        tt.iter().map(|&t| peak(12.0, t)).collect(),
    ));
    fig
}

fn m_sq_figure() -> Figure {
    let t: Vec<f64> = (0..10).map(|i| 0.05 * f64::from(i)).collect();
    let mut fig = Figure::new(
        "m_st_sq",
        "Staggered order",
        notation::TEMPERATURE,
        notation::M_ST_SQ,
    );
    let y: Vec<f64> = t
        .iter()
        .map(|&t| 1.0 / (1.0 + (t / 0.2_f64).powi(8)))
        .collect();
    fig.series.push(Series::points(
        "L = 16",
        t.clone(),
        y.clone(),
        vec![0.01; 10],
    ));
    fig.series.push(Series {
        style: SeriesStyle::LinePoints,
        ..Series::points("L = 32", t, y, vec![0.02; 10])
    });
    fig
}

fn checkerboard(n: usize) -> MapFigure {
    let values = (0..n * n).map(|k| if (k % n + k / n).is_multiple_of(2) { 1.0 } else { -1.0 }).collect();
    let panel = MapPanel { title: String::new(), nx: n, ny: n, x_range: (0.0, n as f64), y_range: (0.0, n as f64), values };
    one_panel("spins_afm", "AFM checkerboard", MapKind::Spin, panel)
}

fn bump_map() -> MapFigure {
    let (nx, ny) = (24, 20);
    let values = (0..nx * ny)
        .map(|k| {
            let (x, y) = ((k % nx) as f64 - 11.5, (k / nx) as f64 - 9.5);
            0.8 * (-(x * x + y * y) / 18.0).exp() - 0.1
        })
        .collect();
    let panel = MapPanel { title: "one dilation".into(), nx, ny, x_range: (0.0, 24.0), y_range: (0.0, 20.0 * 3f64.sqrt() / 2.0), values };
    let kind = MapKind::Height { colorbar_label: "h / a_{0}".into() };
    one_panel("height_dilation", "Relaxed height, positive dilation", kind, panel)
}

fn render_set(dir: &Path) {
    for fig in [chi_figure(), m_sq_figure()] {
        assert!(matches!(
            render_figure_svg(&fig, dir),
            Ok(FigureOutcome::Written { .. })
        ));
    }
    assert!(matches!(
        render_map_svg(&checkerboard(8), dir),
        Ok(FigureOutcome::Written { .. })
    ));
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).expect("file written")
}

#[test]
fn rendering_twice_gives_identical_bytes_without_paths() {
    let (a, b) = (tmp(), tmp());
    render_set(a.path());
    render_set(b.path());
    for file in [
        "chi_prime.svg",
        "chi_prime.csv",
        "chi_prime.json",
        "m_st_sq.svg",
        "m_st_sq.csv",
        "m_st_sq.json",
        "spins_afm.svg",
        "spins_afm.csv",
        "spins_afm.json",
    ] {
        let bytes = read(&a.path().join(file));
        assert_eq!(
            bytes,
            read(&b.path().join(file)),
            "{file} differs between two renders"
        );
        let text = String::from_utf8(bytes).expect("UTF-8");
        let dir_name = a
            .path()
            .file_name()
            .and_then(|n| n.to_str())
            .expect("dir name");
        assert!(
            !text.contains(dir_name) && !text.contains("/tmp"),
            "{file} names its directory"
        );
    }
    // No temporary file is left behind by the atomic writes.
    let leftovers: Vec<_> = std::fs::read_dir(a.path())
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn svg_sets_markup_as_tspans_and_labels_with_fixed_precision() {
    let dir = tmp();
    render_figure_svg(&m_sq_figure(), dir.path()).expect("rendered");
    let svg = String::from_utf8(read(&dir.path().join("m_st_sq.svg"))).expect("UTF-8");
    // Axis labels are 18 px: the subscript 12.6 px, shifted 0.21 · 18 = 3.78 px.
    assert!(svg.contains("⟨m<tspan font-size=\"12.60\" dy=\"3.78\">st</tspan><tspan dy=\"-3.78\">²⟩</tspan>"), "{svg}");
    assert!(!svg.contains(['\u{E000}', '\u{E001}', '\u{E002}', '\u{E003}']));
    // y spans about 0…1 with step 0.2: every y label has one decimal.
    for label in ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"] {
        assert!(
            svg.contains(&format!(">\n{label}\n</text>"))
                || svg.contains(&format!(">{label}\n</text>")),
            "{label}"
        );
    }
}

/// Bitwise equality of two figures (NaN == NaN).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn data_round_trip_is_exact_for_finite_values() {
    let mut fig = chi_figure();
    fig.title = "two\nlines, \\ and \"quotes\"".into();
    fig.series[0].key = SeriesKey::new("data").layout(Layout::Negative).size(16).temperature(0.1 + 0.2);
    fig.series.push(Series {
        label: "odd, \"label\" α_{T}".into(),
        key: SeriesKey::new("odd_kind"),
        style: SeriesStyle::LinePoints,
        x: vec![0.1 + 0.2, 1e-300, -0.0, 5e-324, f64::MAX, 3.0],
        y: vec![
            1.0 / 3.0,
            f64::NAN,
            f64::INFINITY,
            -1e300,
            2.0_f64.sqrt(),
            f64::NEG_INFINITY,
        ],
        y_err: Some(vec![0.0, 1e-17, f64::NAN, 1.0, 0.5, 0.25]),
    });
    fig.series.push(Series::line("", Vec::new(), Vec::new()));
    let dir = tmp();
    render_figure_svg(&fig, dir.path()).expect("rendered");
    let back = read_figure(&dir.path().join("chi_prime.csv")).expect("read back");
    let StoredFigure::Plot(back) = back else {
        panic!("a plot was written")
    };
    assert_eq!(
        (
            &back.name,
            &back.title,
            &back.x_label,
            &back.y_label,
            back.x_scale,
            back.y_scale
        ),
        (
            &fig.name,
            &fig.title,
            &fig.x_label,
            &fig.y_label,
            fig.x_scale,
            fig.y_scale
        )
    );
    assert_eq!(back.series.len(), fig.series.len());
    // Non-finite values are written empty and read back as NaN.
    let finite = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| if x.is_finite() { *x } else { f64::NAN }).collect() };
    for (a, b) in fig.series.iter().zip(&back.series) {
        assert_eq!((&a.label, a.style, &a.key), (&b.label, b.style, &b.key));
        assert!(
            same_bits(&finite(&a.x), &b.x) && same_bits(&finite(&a.y), &b.y),
            "series {:?}",
            a.label
        );
        match (&a.y_err, &b.y_err) {
            (Some(ea), Some(eb)) => assert!(same_bits(&finite(ea), eb)),
            (None, None) => {}
            _ => panic!("error bars lost for {:?}", a.label),
        }
    }

    let map = bump_map();
    render_map_svg(&map, dir.path()).expect("rendered");
    let StoredFigure::Map(back) =
        read_figure(&dir.path().join("height_dilation.csv")).expect("read")
    else {
        panic!("a map was written")
    };
    assert_eq!(back, map);
    // Every CSV line has as many fields as the header and no comment line.
    for name in ["chi_prime.csv", "height_dilation.csv"] {
        let text = String::from_utf8(read(&dir.path().join(name))).expect("UTF-8");
        let table = crate::csv::CsvTable::parse(Path::new(name), &text, crate::csv::Comments::None).expect("plain CSV");
        assert!(!text.contains('#') && !table.rows.is_empty(), "{name}");
    }
}

#[test]
fn diff_of_a_set_against_itself_is_clean() {
    let dir = tmp();
    render_set(dir.path());
    let report = diff(dir.path(), dir.path(), &DiffOptions::default()).expect("diff");
    assert!(report.is_clean(), "{report}");
    assert_eq!(report.figures.len(), 3);
    assert!(
        report
            .to_string()
            .starts_with("3 figures compared, 0 changed")
    );
}

/// Copies every file of `from` into `to`.
fn copy_set(from: &Path, to: &Path) {
    for entry in std::fs::read_dir(from).expect("dir") {
        let path = entry.expect("entry").path();
        std::fs::copy(&path, to.join(path.file_name().expect("name"))).expect("copy");
    }
}

/// Moves the `point`-th y of series `label` of the plot `name` in set `dir` by `shift`, rewriting its
/// CSV through the renderer.
fn perturb(dir: &Path, name: &str, label: &str, point: usize, shift: f64) {
    let StoredFigure::Plot(mut fig) = read_figure(&dir.join(format!("{name}.csv"))).expect("read")
    else {
        panic!("{name} is a plot")
    };
    let s = fig
        .series
        .iter_mut()
        .find(|s| s.label == label)
        .expect("series exists");
    s.y[point] += shift;
    render_figure_svg(&fig, dir).expect("re-rendered");
}

#[test]
fn a_perturbed_table_fails_naming_that_figure_and_series() {
    let (old, new, overlays) = (tmp(), tmp(), tmp());
    render_set(old.path());
    copy_set(old.path(), new.path());
    // Point 4 of L = 16 has error 0.01 on both sides: σ = 0.01·√2; shift by 10σ.
    perturb(
        new.path(),
        "m_st_sq",
        "L = 16",
        4,
        10.0 * 0.01 * 2f64.sqrt(),
    );
    let opts = DiffOptions {
        overlay_dir: Some(overlays.path().to_path_buf()),
        ..DiffOptions::default()
    };
    let report = diff(old.path(), new.path(), &opts).expect("diff");
    assert!(!report.is_clean());
    let changed: Vec<_> = report.changed().collect();
    assert_eq!(changed.len(), 1);
    assert_eq!(changed[0].name, "m_st_sq");
    let FigureChange::Compared {
        series,
        overlay,
        meta,
    } = &changed[0].change
    else {
        panic!("compared")
    };
    assert!(meta.is_empty());
    let moved: Vec<_> = series.iter().filter(|s| !s.is_clean()).collect();
    assert_eq!(moved.len(), 1);
    assert_eq!(moved[0].label, "L = 16");
    let SeriesChange::Compared {
        moved: n,
        largest: Some(m),
        compared,
        ..
    } = &moved[0].change
    else {
        panic!()
    };
    assert_eq!((*n, *compared), (1, 10));
    assert_eq!(m.unit, MoveUnit::Sigma);
    assert!(
        (m.size - 10.0).abs() < 1e-9,
        "10σ shift measured as {}σ (round-off only)",
        m.size
    );
    assert_eq!(m.at, PointAt::X(0.2));
    let text = report.to_string();
    assert!(text.contains("m_st_sq: CHANGED"), "{text}");
    assert!(
        text.contains("series \"L = 16\": 1 of 10 points moved, largest 10.00σ at x = 0.2"),
        "{text}"
    );
    let overlay = overlay.as_ref().expect("overlay written");
    assert_eq!(overlay, &overlays.path().join("m_st_sq.overlay.svg"));
    assert!(
        String::from_utf8(read(overlay))
            .expect("UTF-8")
            .contains("baseline")
    );
}

#[test]
fn tolerance_boundary_is_k_sigma() {
    for (shift_sigma, clean) in [(2.9, true), (3.1, false)] {
        let (old, new) = (tmp(), tmp());
        render_set(old.path());
        copy_set(old.path(), new.path());
        // Point 0 of L = 32: errors 0.02 on both sides, σ = 0.02·√2.
        perturb(
            new.path(),
            "m_st_sq",
            "L = 32",
            0,
            shift_sigma * 0.02 * 2f64.sqrt(),
        );
        let report = diff(old.path(), new.path(), &DiffOptions::default()).expect("diff");
        assert_eq!(report.is_clean(), clean, "{shift_sigma}σ: {report}");
    }
    // Series without errors: absolute + relative tolerance, 1e-12 + 1e-9·|y_old|.
    let (old, new) = (tmp(), tmp());
    render_set(old.path());
    copy_set(old.path(), new.path());
    let StoredFigure::Plot(fig) = read_figure(&old.path().join("chi_prime.csv")).expect("read")
    else {
        panic!()
    };
    let y0 = fig.series[2].y[3];
    perturb(new.path(), "chi_prime", "theory, c = 1", 3, 0.9e-9 * y0);
    assert!(
        diff(old.path(), new.path(), &DiffOptions::default())
            .expect("diff")
            .is_clean()
    );
    perturb(new.path(), "chi_prime", "theory, c = 1", 3, 0.3e-9 * y0);
    let report = diff(old.path(), new.path(), &DiffOptions::default()).expect("diff");
    let changed: Vec<_> = report.changed().map(|f| f.name.as_str()).collect();
    assert_eq!(
        changed,
        ["chi_prime"],
        "1.2e-9 relative exceeds 1e-9 + 1e-12"
    );
}

#[test]
fn missing_and_added_figures_series_and_points_are_changes() {
    let (old, new) = (tmp(), tmp());
    render_set(old.path());
    copy_set(old.path(), new.path());
    std::fs::remove_file(new.path().join("spins_afm.json")).expect("remove");
    let mut fig = m_sq_figure();
    fig.series.remove(0);
    fig.series[0].x.pop();
    fig.series[0].y.pop();
    fig.series[0].y_err.as_mut().map(Vec::pop);
    fig.series
        .push(Series::line("fit", vec![0.0, 1.0], vec![1.0, 0.0]));
    render_figure_svg(&fig, new.path()).expect("rendered");
    let mut extra = m_sq_figure();
    extra.name = "extra".into();
    render_figure_svg(&extra, new.path()).expect("rendered");
    let report = diff(old.path(), new.path(), &DiffOptions::default()).expect("diff");
    let by_name = |n: &str| report.figures.iter().find(|f| f.name == n).expect("listed");
    assert_eq!(by_name("spins_afm").change, FigureChange::Missing);
    assert_eq!(by_name("extra").change, FigureChange::Added);
    assert!(by_name("chi_prime").is_clean());
    let FigureChange::Compared { series, .. } = &by_name("m_st_sq").change else {
        panic!()
    };
    assert_eq!(series[0].change, SeriesChange::Missing);
    assert!(
        matches!(&series[1].change, SeriesChange::Compared { moved: 0, x_missing, .. } if x_missing == &[0.45])
    );
    assert_eq!(
        (series[2].label.as_str(), &series[2].change),
        ("fit", &SeriesChange::Added)
    );
    let text = report.to_string();
    assert!(
        text.contains("spins_afm: MISSING in new set") && text.contains("extra: ADDED in new set"),
        "{text}"
    );
    assert!(
        text.contains("series \"L = 32\": 1 x values missing (0.45)"),
        "{text}"
    );
}

#[test]
fn a_figure_without_data_is_skipped_with_what_it_needs() {
    let dir = tmp();
    let mut fig = chi_figure();
    render_figure_svg(&fig, dir.path()).expect("rendered");
    fig.needs = "summary tables with chi_prime for at least one size".into();
    for s in &mut fig.series {
        s.x.clear();
        s.y.clear();
        s.y_err = s.y_err.as_ref().map(|_| Vec::new());
    }
    let outcome = render_figure_svg(&fig, dir.path()).expect("skip is not an error");
    assert_eq!(
        outcome.to_string(),
        "skipped chi_prime: needs summary tables with chi_prime for at least one size"
    );
    assert!(
        !dir.path().join("chi_prime.svg").exists() && !dir.path().join("chi_prime.csv").exists()
    );
    fig.series.clear();
    assert!(matches!(
        render_figure_svg(&fig, dir.path()),
        Ok(FigureOutcome::Skipped { .. })
    ));
    // Only non-positive values on a log axis: nothing to draw either.
    let mut neg = chi_figure();
    neg.series.truncate(1);
    neg.series[0].y.iter_mut().for_each(|y| *y = -*y);
    let outcome = render_figure_svg(&neg, dir.path()).expect("skip");
    assert_eq!(
        outcome.to_string(),
        "skipped chi_prime: needs finite points (positive on log axes)"
    );
    let empty_map = MapFigure { panels: vec![MapPanel::empty("")], needs: "a relaxed state".into(), ..checkerboard(4) };
    assert_eq!(
        render_map_svg(&empty_map, dir.path())
            .expect("skip")
            .to_string(),
        "skipped spins_afm: needs a relaxed state"
    );
}

#[test]
fn inconsistent_data_is_an_error_naming_the_figure() {
    let dir = tmp();
    let mut fig = chi_figure();
    fig.series[1].y.pop();
    let err = render_figure_svg(&fig, dir.path()).expect_err("length mismatch");
    assert_eq!(
        err.to_string(),
        "figure chi_prime: series \"L = 16\": 12 x values but 11 y values"
    );
    let mut fig = chi_figure();
    fig.name = "../escape".into();
    assert!(matches!(
        render_figure_svg(&fig, dir.path()),
        Err(FigureError::InvalidName { .. })
    ));
    let mut map = checkerboard(4);
    map.panels[0].values[5] = 0.5;
    let err = render_map_svg(&map, dir.path()).expect_err("not a spin");
    assert_eq!(
        err.to_string(),
        "figure spins_afm: panel 0: spin map cell (1, 1) is 0.5, not ±1"
    );
}

#[test]
fn checkerboard_spin_map_draws_one_cell_per_spin() {
    let dir = tmp();
    let n = 8;
    render_map_svg(&checkerboard(n), dir.path()).expect("rendered");
    let svg = String::from_utf8(read(&dir.path().join("spins_afm.svg"))).expect("UTF-8");
    // A checkerboard has no equal neighbours in a row, so no cells merge: n²/2 cells of each colour,
    // plus one legend swatch each.
    assert_eq!(svg.matches("fill=\"#B2182B\"").count(), n * n / 2 + 1);
    assert_eq!(svg.matches("fill=\"#2166AC\"").count(), n * n / 2 + 1);
    // A uniform map merges every row into one rectangle.
    let mut uniform = checkerboard(n);
    uniform.panels[0].values.iter_mut().for_each(|v| *v = 1.0);
    render_map_svg(&uniform, dir.path()).expect("rendered");
    let svg = String::from_utf8(read(&dir.path().join("spins_afm.svg"))).expect("UTF-8");
    assert_eq!(svg.matches("fill=\"#B2182B\"").count(), n + 1);
}

/// Renders one sample of every figure kind; with `PUCKER_FIGURE_SAMPLES=DIR` they are kept there for
/// looking at (e.g. `rsvg-convert`).
#[test]
fn render_samples_of_every_kind() {
    let keep = std::env::var_os("PUCKER_FIGURE_SAMPLES").map(std::path::PathBuf::from);
    let scratch = tmp();
    let dir = keep.as_deref().unwrap_or(scratch.path());
    std::fs::create_dir_all(dir).expect("sample dir");
    render_set(dir);
    render_map_svg(&bump_map(), dir).expect("height map");
    // Every paper label on one figure each, α_T with negative values and a theory line.
    let t: Vec<f64> = (1..=15).map(|i| 0.03 * f64::from(i)).collect();
    let mut alpha = Figure::new(
        "alpha_t",
        "Thermal expansion",
        notation::TEMPERATURE,
        notation::ALPHA_T,
    );
    let bump = |t: f64| -2.0e-3 + 6.0e-3 * (-(t - 0.21f64).powi(2) / 0.002).exp();
    for (k, name) in ["pristine", "positive", "negative"].into_iter().enumerate() {
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                if k == 0 {
                    -2.0e-3 - 1e-3 * t
                } else {
                    bump(t) * (1.0 - 0.3 * k as f64)
                }
            })
            .collect();
        alpha
            .series
            .push(Series::points(name, t.clone(), y, vec![3e-4; t.len()]));
    }
    alpha.series.push(Series::line(
        "pristine theory",
        t.clone(),
        t.iter().map(|&t| -2.0e-3 - 1e-3 * t).collect(),
    ));
    render_figure_svg(&alpha, dir).expect("alpha");
    let q: Vec<f64> = (0..30)
        .map(|i| 10f64.powf(-1.5 + 0.1 * f64::from(i)))
        .collect();
    let mut collapse = Figure::new(
        "height_collapse",
        "Height spectrum collapse",
        notation::Q_OVER_Q_TH,
        notation::HEIGHT_SPECTRUM_COLLAPSE,
    );
    collapse.x_scale = Scale::Log;
    collapse.y_scale = Scale::Log;
    for temp in [0.1, 0.2, 0.4] {
        let y: Vec<f64> = q.iter().map(|&q| 1.0 + q.powf(-0.8) * temp).collect();
        let e = y.iter().map(|y| 0.08 * y).collect();
        collapse
            .series
            .push(Series::points(format!("T = {temp:.2}"), q.clone(), y, e));
    }
    collapse
        .series
        .push(Series::line("harmonic", q.clone(), vec![1.0; q.len()]));
    render_figure_svg(&collapse, dir).expect("collapse");
    let mut binder = Figure::new("binder", "", notation::TEMPERATURE, notation::BINDER);
    binder.series.push(Series {
        style: SeriesStyle::LinePoints,
        ..Series::points(
            "L = 64",
            t.clone(),
            t.iter()
                .map(|t| 2.0 / 3.0 / (1.0 + (t / 0.2f64).powi(6)))
                .collect(),
            vec![0.01; t.len()],
        )
    });
    render_figure_svg(&binder, dir).expect("binder");
    let report = diff(dir, dir, &DiffOptions::default()).expect("diff");
    assert!(report.is_clean(), "{report}");
    assert_eq!(report.figures.len(), 7);
    // An overlay of a moved χ′ (not a figure: no CSV, so the set above stays the same).
    let mut moved = chi_figure();
    moved.series[1].y.iter_mut().for_each(|y| *y *= 1.15);
    let overlay = render_overlay(&chi_figure(), &moved, dir).expect("overlay");
    assert_eq!(overlay, dir.join("chi_prime.overlay.svg"));
}

#[test]
fn panels_round_trip_and_a_changed_panel_is_named() {
    let (old, new) = (tmp(), tmp());
    let mut map = checkerboard(4);
    map.columns = 2;
    let mut second = checkerboard(6).panels.remove(0);
    second.title = "L_{N} = 12".into();
    map.panels.push(second);
    map.panels.push(MapPanel::empty("no data here"));
    render_map_svg(&map, old.path()).expect("rendered");
    let StoredFigure::Map(back) = read_figure(&old.path().join("spins_afm.json")).expect("read") else {
        panic!("a map")
    };
    assert_eq!(back, map);
    map.panels[1].values[7] = -map.panels[1].values[7];
    render_map_svg(&map, new.path()).expect("rendered");
    let report = diff(old.path(), new.path(), &DiffOptions::default()).expect("diff");
    let text = report.to_string();
    assert!(text.contains("cells of panel 1 (L_{N} = 12)") && text.contains("1 of 36"), "{text}");
}
