//! Small formatting helpers shared by the figure builders: numbers, sizes, legend labels.

use pucker::lattice::Layout;

/// Every layout, in the order of series and tables.
pub(super) const LAYOUTS: [Layout; 3] = [Layout::Pristine, Layout::Positive, Layout::Negative];
/// The layouts with dilations.
pub(super) const PUCKERED: [Layout; 2] = [Layout::Positive, Layout::Negative];

/// Words for titles.
pub(super) fn describe(layout: Layout) -> &'static str {
    match layout {
        Layout::Pristine => "pristine sheet",
        Layout::Positive => "positive dilations",
        Layout::Negative => "negative dilations",
    }
}

/// A temperature for labels and names: at most 3 decimals, trailing zeros dropped (0.2, 0.215).
pub(super) fn fmt_t(t: f64) -> String {
    if t != 0.0 && t.abs() < 1e-3 {
        return format!("{t:.2e}");
    }
    let s = format!("{t:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// `v ± e` with 3 decimals (`v` alone where `e` is missing).
pub(super) fn fmt_pm(v: f64, e: f64) -> String {
    if e.is_finite() { format!("{v:.3} ± {e:.3}") } else { format!("{v:.3}") }
}

/// `L_N = n` with label markup.
pub(super) fn size_label(n_side: u32) -> String {
    format!("L_{{N}} = {n_side}")
}

/// Legend labels holding only the parts that differ between series, and the common parts (joined by
/// ", ") for the title. `parts[i]` are the label parts of series `i`, all of equal length.
pub(super) fn compact(parts: &[Vec<String>]) -> (Vec<String>, String) {
    let width = parts.first().map_or(0, Vec::len);
    let varies: Vec<bool> = (0..width).map(|k| parts.iter().any(|p| p[k] != parts[0][k])).collect();
    let pick = |p: &Vec<String>, keep: bool| {
        p.iter().zip(&varies).filter(|(_, v)| **v == keep).map(|(s, _)| s.as_str()).collect::<Vec<_>>().join(", ")
    };
    let labels = parts.iter().map(|p| pick(p, true)).collect();
    let common = parts.first().map_or(String::new(), |p| pick(p, false));
    (labels, common)
}

/// `title — common`, or `title` when `common` is empty.
pub(super) fn with_common(title: &str, common: &str) -> String {
    if common.is_empty() { title.to_string() } else { format!("{title} — {common}") }
}

/// At most `max` items spread evenly over `items` (first and last included), in order.
pub(super) fn spread<T: Clone>(items: &[T], max: usize) -> Vec<T> {
    if items.len() <= max || max < 2 {
        return items.iter().take(max).cloned().collect();
    }
    let n = items.len() - 1;
    (0..max).map(|k| items[(k * n + (max - 1) / 2) / (max - 1)].clone()).collect()
}

/// An `f64` ordered by [`f64::total_cmp`], for map keys.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ordered(pub f64);

impl PartialEq for Ordered {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0).is_eq()
    }
}
impl Eq for Ordered {}
impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// Whether any value is finite.
pub(super) fn has_finite(v: &[f64]) -> bool {
    v.iter().any(|y| y.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_keep_only_what_varies() {
        let parts = |v: &[[&str; 3]]| -> Vec<Vec<String>> {
            v.iter().map(|p| p.iter().map(|s| s.to_string()).collect()).collect()
        };
        let (labels, common) = compact(&parts(&[["positive", "L 8", "T 1"], ["positive", "L 12", "T 1"]]));
        assert_eq!(labels, ["L 8", "L 12"]);
        assert_eq!(common, "positive, T 1");
        let (labels, common) = compact(&parts(&[["a", "b", "c"]]));
        assert_eq!(labels, [""]);
        assert_eq!(common, "a, b, c");
    }

    #[test]
    fn spread_keeps_both_ends_and_even_spacing() {
        let v: Vec<u32> = (0..11).collect();
        assert_eq!(spread(&v, 6), [0, 2, 4, 6, 8, 10]);
        assert_eq!(spread(&v, 3), [0, 5, 10]);
        assert_eq!(spread(&v[..4], 6), [0, 1, 2, 3]);
        assert_eq!(spread(&v, 1), [0]);
    }

    #[test]
    fn temperatures_print_with_at_most_three_decimals() {
        assert_eq!(fmt_t(0.2), "0.2");
        assert_eq!(fmt_t(0.21000000000000002), "0.21");
        assert_eq!(fmt_t(0.2155), "0.215");
        assert_eq!(fmt_t(0.0), "0");
        assert_eq!(fmt_t(10.0), "10");
        assert_eq!(fmt_t(2e-4), "2.00e-4");
    }
}
