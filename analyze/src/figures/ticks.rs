//! Axis ranges and tick marks: "nice" steps 1, 2, 5 × 10^k on linear axes, decades (with 2…9 minors)
//! on log axes; labels with a fixed precision per axis and a typographic minus sign.

use super::Scale;

/// Ticks of one axis; positions are in axis space (the value on a linear axis, log10 of it on a log
/// axis).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Ticks {
    /// Labelled ticks: (position, label).
    pub major: Vec<(f64, String)>,
    /// Unlabelled short ticks.
    pub minor: Vec<f64>,
}

/// Maps a data value to axis space, `None` where the axis cannot show it.
pub(crate) fn to_axis(scale: Scale, v: f64) -> Option<f64> {
    let t = match scale {
        Scale::Linear => v,
        Scale::Log if v > 0.0 => v.log10(),
        Scale::Log => return None,
    };
    t.is_finite().then_some(t)
}

/// The axis-space interval shown for data spanning axis-space `[lo, hi]`: 5 % padding on each side; a
/// single value gets ±10 % of itself (±1 at 0) on a linear axis, ±0.5 decade on a log axis.
pub(crate) fn padded(scale: Scale, lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if span > 0.0 {
        return (lo - 0.05 * span, hi + 0.05 * span);
    }
    let half = match scale {
        Scale::Log => 0.5,
        Scale::Linear if lo == 0.0 => 1.0,
        Scale::Linear => 0.1 * lo.abs(),
    };
    (lo - half, hi + half)
}

/// `v` with a typographic minus (U+2212), as tick labels are set.
fn minus(s: String) -> String {
    s.replace('-', "−")
}

/// Unicode superscript of an integer, e.g. −3 → "⁻³".
pub(crate) fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// Ticks for the linear interval `[lo, hi]` (lo < hi): about six intervals of a step 1, 2 or 5 × 10^k;
/// labels with as many decimals as the step needs, or `m×10ⁿ` with a common precision when the values
/// reach 10⁵ or the step is below 10⁻³.
pub(crate) fn linear(lo: f64, hi: f64) -> Ticks {
    let raw = (hi - lo) / 6.0;
    let exp = raw.log10().floor();
    let mag = 10f64.powf(exp);
    let f = raw / mag;
    let (nice, minors) = if f < 1.5 {
        (1.0, 5)
    } else if f < 3.0 {
        (2.0, 4)
    } else if f < 7.0 {
        (5.0, 5)
    } else {
        (10.0, 5)
    };
    let step = nice * mag;
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let values: Vec<f64> = (first..=last).map(|i| i as f64 * step).collect();
    let step_exp = (step.log10() + 1e-9).floor() as i32;
    let max_abs = values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let scientific = max_abs >= 1e5 || step < 1e-3;
    let major = values
        .iter()
        .map(|&v| {
            // `v` is an integer multiple of `step`, so the zero tick is exactly +0.
            let label = if scientific && v == 0.0 {
                "0".to_string()
            } else if scientific {
                let e = (max_abs.log10() + 1e-9).floor() as i32;
                let decimals = (e - step_exp).max(0) as usize;
                let m = v / 10f64.powi(e);
                format!("{m:.decimals$}×10{}", superscript(e))
            } else {
                let decimals = (-step_exp).max(0) as usize;
                format!("{v:.decimals$}")
            };
            (v, minus(label))
        })
        .collect();
    let minor_step = step / f64::from(minors);
    let first_minor = (lo / minor_step - 1e-9).ceil() as i64;
    let last_minor = (hi / minor_step + 1e-9).floor() as i64;
    let minor = (first_minor..=last_minor)
        .filter(|i| i.rem_euclid(i64::from(minors)) != 0)
        .map(|i| i as f64 * minor_step)
        .collect();
    Ticks { major, minor }
}

/// A tick value m × 10^d as (m, d).
type MantissaExp = (i32, i32);

/// Ticks for the log interval with exponents `[lo, hi]` (log10 of the values, lo < hi). Two or more
/// decades inside: a tick per decade (every n-th when more than 7), minors at 2…9 × 10^k; less: ticks
/// at 1, 2, 5 × 10^k (all of 1…9 when that gives fewer than 3). Labels are decimals when every tick
/// lies in [10⁻³, 10⁴], else `10ⁿ` / `m×10ⁿ`.
pub(crate) fn log(lo: f64, hi: f64) -> Ticks {
    let inside = |t: f64| t >= lo - 1e-9 && t <= hi + 1e-9;
    let d0 = (lo - 1e-9).ceil() as i32;
    let d1 = (hi + 1e-9).floor() as i32;
    let decades = d1 - d0 + 1;
    let all_mantissas = |ms: &[i32]| -> Vec<MantissaExp> {
        ((lo.floor() as i32)..=(hi.ceil() as i32))
            .flat_map(|d| ms.iter().map(move |&m| (m, d)))
            .filter(|&(m, d)| inside(f64::from(m).log10() + f64::from(d)))
            .collect()
    };
    let (major_md, minor_md): (Vec<MantissaExp>, Vec<MantissaExp>) = if decades >= 2 {
        let every = (decades + 6) / 7;
        let major: Vec<_> = (d0..=d1)
            .filter(|d| d.rem_euclid(every) == 0)
            .map(|d| (1, d))
            .collect();
        let minor = if every == 1 {
            all_mantissas(&[2, 3, 4, 5, 6, 7, 8, 9])
        } else {
            (d0..=d1)
                .filter(|d| d.rem_euclid(every) != 0)
                .map(|d| (1, d))
                .collect()
        };
        (major, minor)
    } else {
        let coarse = all_mantissas(&[1, 2, 5]);
        if coarse.len() >= 3 {
            (coarse, all_mantissas(&[3, 4, 6, 7, 8, 9]))
        } else {
            (all_mantissas(&[1, 2, 3, 4, 5, 6, 7, 8, 9]), Vec::new())
        }
    };
    let decimal = major_md.iter().all(|&(_, d)| (-3..=4).contains(&d));
    let major = major_md
        .iter()
        .map(|&(m, d)| {
            let label = if decimal {
                let decimals = (-d).max(0) as usize;
                format!("{:.decimals$}", f64::from(m) * 10f64.powi(d))
            } else if m == 1 {
                format!("10{}", superscript(d))
            } else {
                format!("{m}×10{}", superscript(d))
            };
            (f64::from(m).log10() + f64::from(d), label)
        })
        .collect();
    let minor = minor_md
        .iter()
        .map(|&(m, d)| f64::from(m).log10() + f64::from(d))
        .collect();
    Ticks { major, minor }
}

/// Ticks of an axis of the given scale over axis-space `[lo, hi]`.
pub(crate) fn ticks(scale: Scale, lo: f64, hi: f64) -> Ticks {
    match scale {
        Scale::Linear => linear(lo, hi),
        Scale::Log => log(lo, hi),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(t: &Ticks) -> Vec<&str> {
        t.major.iter().map(|(_, l)| l.as_str()).collect()
    }

    #[test]
    fn linear_steps_are_nice_with_fixed_precision() {
        assert_eq!(
            labels(&linear(0.0, 1.0)),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        assert_eq!(
            labels(&linear(-0.03, 0.27)),
            ["0.00", "0.05", "0.10", "0.15", "0.20", "0.25"]
        );
        assert_eq!(
            labels(&linear(-12.0, 3.0)),
            ["−12", "−10", "−8", "−6", "−4", "−2", "0", "2"]
        );
        assert_eq!(
            labels(&linear(0.0, 4e5)),
            [
                "0",
                "0.5×10⁵",
                "1.0×10⁵",
                "1.5×10⁵",
                "2.0×10⁵",
                "2.5×10⁵",
                "3.0×10⁵",
                "3.5×10⁵",
                "4.0×10⁵"
            ]
        );
    }

    #[test]
    fn log_ticks_by_decade_or_mantissa() {
        assert_eq!(labels(&log(-2.1, 1.2)), ["0.01", "0.1", "1", "10"]);
        // Minors: 2…9 × 10^k for k = −2, −1, 0, plus 8e-3 and 9e-3 above 10^−2.1 ≈ 7.9e-3.
        assert_eq!(log(-2.1, 1.2).minor.len(), 8 * 3 + 2);
        assert_eq!(labels(&log(-0.4, 0.8)), ["0.5", "1", "2", "5"]);
        assert_eq!(
            labels(&log(-6.0, 6.0)),
            ["10⁻⁶", "10⁻⁴", "10⁻²", "10⁰", "10²", "10⁴", "10⁶"]
        );
    }
}
