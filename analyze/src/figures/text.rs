//! Label markup (`_{sub}`, `^{sup}`), text width estimates, and the SVG post-pass that turns markup
//! into `<tspan>` baseline shifts.
//!
//! plotters escapes text, so markup travels through it as private-use characters and is rewritten in
//! the finished SVG string. A sub/superscript is set at 70 % of the size of its `<text>`, shifted by
//! 0.21 em (sub, down) or 0.42 em (sup, up) of that size; the text after it is shifted back by the same
//! distance. Sizes and shifts are absolute (user units, i.e. px), never percentages or em: some SVG
//! converters (cairosvg) take a percentage font size relative to the page, not to the parent text.

/// Marks the start of a subscript inside text handed to plotters.
const SUB_START: char = '\u{E000}';
/// Marks the start of a superscript.
const SUP_START: char = '\u{E001}';
/// Marks the end of a subscript.
const SUB_END: char = '\u{E002}';
/// Marks the end of a superscript.
const SUP_END: char = '\u{E003}';

/// Size of sub/superscripts relative to the parent text.
const SCRIPT_SCALE: f64 = 0.7;
/// Baseline shift of a subscript, in em of the parent text (downwards).
const SUB_SHIFT: f64 = 0.21;
/// Baseline shift of a superscript, in em of the parent text (upwards).
const SUP_SHIFT: f64 = 0.42;

/// One run of a label.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Run {
    Normal(String),
    Sub(String),
    Sup(String),
}

/// Splits `label` into runs; `_{` / `^{` open a script closed by the next `}`. A `_` or `^` not
/// followed by `{`, or an unclosed script, is literal text.
fn parse(label: &str) -> Vec<Run> {
    let mut runs = Vec::new();
    let mut normal = String::new();
    let mut rest = label;
    while let Some(pos) = rest.find(['_', '^']) {
        let (before, tail) = rest.split_at(pos);
        normal.push_str(before);
        let sub = tail.starts_with('_');
        match tail[1..]
            .strip_prefix('{')
            .and_then(|t| t.find('}').map(|end| (t, end)))
        {
            Some((t, end)) => {
                if !normal.is_empty() {
                    runs.push(Run::Normal(std::mem::take(&mut normal)));
                }
                let script = t[..end].to_string();
                runs.push(if sub {
                    Run::Sub(script)
                } else {
                    Run::Sup(script)
                });
                rest = &t[end + 1..];
            }
            None => {
                normal.push_str(&tail[..1]);
                rest = &tail[1..];
            }
        }
    }
    normal.push_str(rest);
    if !normal.is_empty() {
        runs.push(Run::Normal(normal));
    }
    runs
}

/// The text to hand to plotters: markup replaced by private-use markers; where there is markup, spaces
/// become no-break spaces, since SVG renderers collapse a space at the start of a `<tspan>`.
pub(crate) fn encode(label: &str) -> String {
    let runs = parse(label);
    let has_markup = runs.iter().any(|r| !matches!(r, Run::Normal(_)));
    let mut out = String::with_capacity(label.len() + 8);
    for run in &runs {
        match run {
            Run::Normal(t) => out.push_str(t),
            Run::Sub(t) => {
                out.push(SUB_START);
                out.push_str(t);
                out.push(SUB_END);
            }
            Run::Sup(t) => {
                out.push(SUP_START);
                out.push_str(t);
                out.push(SUP_END);
            }
        }
    }
    if has_markup {
        out.replace(' ', "\u{a0}")
    } else {
        out
    }
}

/// Advance width of one character in em, coarse DejaVu Sans metrics (what `sans-serif` resolves to on
/// Debian); used only to lay out margins and legends.
fn char_em(c: char) -> f64 {
    match c {
        '0'..='9' => 0.636,
        '.' | ',' | ':' | ';' | 'i' | 'j' | 'l' | '|' | '!' | '\'' | ' ' | '\u{a0}' => 0.3,
        '(' | ')' | '[' | ']' | '{' | '}' | 'f' | 't' | 'r' | '/' => 0.4,
        'm' | 'w' | 'M' | 'W' | '−' | '×' | '⁻' => 0.85,
        'A'..='Z' => 0.72,
        _ => 0.62,
    }
}

/// Estimated width in pixels of `label` (with markup) set at `px` pixels.
pub(crate) fn width_px(label: &str, px: f64) -> f64 {
    parse(label)
        .iter()
        .map(|run| match run {
            Run::Normal(t) => t.chars().map(char_em).sum::<f64>(),
            Run::Sub(t) | Run::Sup(t) => SCRIPT_SCALE * t.chars().map(char_em).sum::<f64>(),
        })
        .sum::<f64>()
        * px
}

/// Rewrites the markers left by [`encode`] in a finished SVG document into `<tspan>` elements.
pub(crate) fn finish_svg(svg: &str) -> String {
    if !svg.contains([SUB_START, SUP_START]) {
        return svg.to_string();
    }
    let mut out = String::with_capacity(svg.len() + 256);
    // Shift (em of the parent size, positive = down) still to apply to the next parent-size text.
    let mut pending = 0.0_f64;
    // Whether a parent-size `<tspan>` carrying a shift back is open.
    let mut reset_open = false;
    // Font size of the current `<text>` element, px.
    let mut parent_px = 16.0_f64;
    for (i, c) in svg.char_indices() {
        if c == '<' && svg[i..].starts_with("<text") {
            let tag = &svg[i..svg[i..].find('>').map_or(svg.len(), |e| i + e)];
            if let Some(v) = tag.split("font-size=\"").nth(1).and_then(|r| r.split('"').next()).and_then(|v| v.parse().ok()) {
                parent_px = v;
            }
        }
        match c {
            SUB_START | SUP_START => {
                if reset_open {
                    out.push_str("</tspan>");
                    reset_open = false;
                }
                let own = if c == SUB_START {
                    SUB_SHIFT
                } else {
                    -SUP_SHIFT
                };
                let dy = (pending + own) * parent_px;
                pending = 0.0;
                let size = SCRIPT_SCALE * parent_px;
                out.push_str(&format!("<tspan font-size=\"{size:.2}\" dy=\"{dy:.2}\">"));
            }
            SUB_END | SUP_END => {
                out.push_str("</tspan>");
                pending = if c == SUB_END { -SUB_SHIFT } else { SUP_SHIFT };
            }
            '<' | '\n' => {
                if reset_open {
                    out.push_str("</tspan>");
                    reset_open = false;
                }
                pending = 0.0;
                out.push(c);
            }
            _ => {
                if pending != 0.0 {
                    out.push_str(&format!("<tspan dy=\"{:.2}\">", pending * parent_px));
                    pending = 0.0;
                    reset_open = true;
                }
                out.push(c);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_scripts_and_keeps_stray_marks_literal() {
        assert_eq!(
            parse("⟨m_{st}²⟩"),
            vec![
                Run::Normal("⟨m".into()),
                Run::Sub("st".into()),
                Run::Normal("²⟩".into())
            ]
        );
        assert_eq!(parse("a_b^{"), vec![Run::Normal("a_b^{".into())]);
        assert_eq!(
            parse("10^{−2}"),
            vec![Run::Normal("10".into()), Run::Sup("−2".into())]
        );
    }

    #[test]
    fn svg_pass_shifts_back_after_each_script_in_absolute_units() {
        // At 20 px: the script is 14 px, shifted 0.21 · 20 = 4.2 px down, and back after it.
        let svg = format!("<text font-size=\"20\">{}\n</text>", encode("α_{T} (1/K)"));
        assert_eq!(
            finish_svg(&svg),
            "<text font-size=\"20\">α<tspan font-size=\"14.00\" dy=\"4.20\">T</tspan>\
             <tspan dy=\"-4.20\">\u{a0}(1/K)</tspan>\n</text>"
        );
        // A superscript right after a subscript combines both shifts: (−0.21 − 0.42) · 10 = −6.3 px.
        let svg = format!("<text font-size=\"10\">{}\n</text>", encode("x_{a}^{b}"));
        assert_eq!(
            finish_svg(&svg),
            "<text font-size=\"10\">x<tspan font-size=\"7.00\" dy=\"2.10\">a</tspan>\
             <tspan font-size=\"7.00\" dy=\"-6.30\">b</tspan>\n</text>"
        );
        assert!(!finish_svg(&svg).contains('%') && !finish_svg(&svg).contains("em\""));
    }

    #[test]
    fn width_counts_characters_not_bytes() {
        // "χ" is two bytes in UTF-8 but one glyph of ≈ 0.62 em.
        assert!((width_px("χ", 10.0) - 6.2).abs() < 1e-12);
        assert!((width_px("x_{ab}", 10.0) - (6.2 + 0.7 * 12.4)).abs() < 1e-12);
    }
}
