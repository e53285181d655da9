//! Figure text with real subscripts and superscripts: a small markup,
//! parsed into runs at one baseline and size, each run drawn and measured
//! with plotters' own font metrics so that the runs line up.
//!
//! Every text of a figure is markup: panel titles, axis names, legend
//! entries, notes at points and the note of an empty panel.
//!
//! - `_x` puts the one character `x` below the baseline, `^x` above it:
//!   `α_c − 24`, `ε^γ`.
//! - `_{…}` and `^{…}` do so for a group, which may nest: `σ_{res}(0)/T`,
//!   `ε^{γ'}`, `ε^{δ_W}`. A group left open runs to the end of the text.
//! - `\` makes the next character literal: `nt\_boundary`. [`escape`]
//!   protects text that comes from data (phase names, labels of
//!   protocols and campaigns).
//! - `_` or `^` before a space or at the end, and braces that open no
//!   group (or close none), are literal; so a text without `_`, `^` or `\`
//!   is one run, drawn exactly as the plain string.
//!
//! Scripts are drawn at 0.7 of the size around them, subscripts 0.14 em
//! below and superscripts 0.48 em above its baseline: DejaVu Sans' own
//! values (`OS/2` ySubscriptYSize 1433, ySubscriptYOffset 286,
//! ySuperscriptYOffset 983, of 2048 units per em).
//!
//! The two backends set a font of plotters size `s` differently: the
//! bitmap rasterises it with its ascent-to-descent height `s` (em
//! `s · 2048/2384`) and its baseline `s/2` below a top anchor; the SVG asks
//! for `font-size = s/1.24` with the baseline `0.76 em` below the anchor.
//! [`Flavor`] holds both, so that the runs of a label keep their places in
//! each. The SVG names DejaVu Sans first (`FONT_FAMILY`): a viewer
//! without it draws another sans-serif, whose runs may sit slightly apart
//! or overlap.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::FONT_FAMILY;

/// Where a run sits relative to the one around it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Script {
    Sub,
    Sup,
}

/// A run of text at one baseline and size.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Segment {
    pub(crate) text: String,
    /// The scripts around the run, outermost first (empty: the baseline).
    pub(crate) scripts: Vec<Script>,
}

const SCRIPT_SCALE: f64 = 1433.0 / 2048.0;
const SUB_DROP: f64 = 286.0 / 2048.0;
const SUP_RISE: f64 = 983.0 / 2048.0;

impl Segment {
    /// Font size relative to the label's.
    fn scale(&self) -> f64 {
        SCRIPT_SCALE.powi(self.scripts.len() as i32)
    }

    /// Baseline height above the label's, in ems of the label's font.
    fn rise(&self) -> f64 {
        let mut rise = 0.0;
        let mut scale = 1.0;
        for s in &self.scripts {
            rise += scale
                * match s {
                    Script::Sub => -SUB_DROP,
                    Script::Sup => SUP_RISE,
                };
            scale *= SCRIPT_SCALE;
        }
        rise
    }
}

/// Collects runs, merging neighbours at the same level.
#[derive(Default)]
struct Runs {
    out: Vec<Segment>,
    buf: String,
    /// Scripts of the open groups.
    open: Vec<Script>,
}

impl Runs {
    fn push(&mut self, text: String, scripts: Vec<Script>) {
        if text.is_empty() {
            return;
        }
        match self.out.last_mut() {
            Some(last) if last.scripts == scripts => last.text.push_str(&text),
            _ => self.out.push(Segment { text, scripts }),
        }
    }

    fn flush(&mut self) {
        let text = std::mem::take(&mut self.buf);
        self.push(text, self.open.clone());
    }

    fn single(&mut self, s: Script, c: char) {
        self.flush();
        let mut scripts = self.open.clone();
        scripts.push(s);
        self.push(c.to_string(), scripts);
    }
}

/// The runs of `markup` (module doc).
pub(crate) fn parse(markup: &str) -> Vec<Segment> {
    let mut r = Runs::default();
    let mut chars = markup.chars();
    while let Some(c) = chars.next() {
        match c {
            '\\' => r.buf.push(chars.next().unwrap_or('\\')),
            '_' | '^' => {
                let s = if c == '_' { Script::Sub } else { Script::Sup };
                match chars.next() {
                    Some('{') => {
                        r.flush();
                        r.open.push(s);
                    }
                    Some('\\') => r.single(s, chars.next().unwrap_or('\\')),
                    Some(n) if !n.is_whitespace() => r.single(s, n),
                    n => {
                        r.buf.push(c);
                        r.buf.extend(n);
                    }
                }
            }
            '}' if !r.open.is_empty() => {
                r.flush();
                r.open.pop();
            }
            _ => r.buf.push(c),
        }
    }
    r.flush();
    r.out
}

/// `text` as markup that draws it unchanged.
pub(crate) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        if matches!(c, '\\' | '_' | '^' | '{' | '}') {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// The characters `markup` draws, without their levels.
pub(crate) fn plain(markup: &str) -> String {
    parse(markup).into_iter().map(|s| s.text).collect()
}

/// How a backend sizes and places text (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Flavor {
    Bitmap,
    Svg,
}

/// DejaVu Sans: units per em, and hhea ascender − descender (1901 + 483),
/// the height ab_glyph scales to the font size.
const UNITS_PER_EM: f64 = 2048.0;
const ASCENT_TO_DESCENT: f64 = 2384.0;

impl Flavor {
    fn em(self, size: f64) -> f64 {
        match self {
            Flavor::Bitmap => size * UNITS_PER_EM / ASCENT_TO_DESCENT,
            Flavor::Svg => size / 1.24,
        }
    }

    /// Depth of the baseline below a text's top anchor.
    fn baseline(self, size: f64) -> f64 {
        match self {
            Flavor::Bitmap => size / 2.0,
            Flavor::Svg => 0.76 * self.em(size),
        }
    }

    /// Advance width of `text`: plotters' estimate (the bitmap's glyph
    /// advances and kerning), measured 64 times larger for sub-pixel
    /// precision, in this backend's em.
    fn advance(self, text: &str, size: f64) -> f64 {
        const FINE: f64 = 64.0;
        let font = (FONT_FAMILY, size * FINE).into_font();
        let w = font.box_size(text).map_or(0, |(w, _)| w) as f64 / FINE;
        w * self.em(size) / Flavor::Bitmap.em(size)
    }
}

/// Which way a label's baseline runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Dir {
    Right,
    /// Rotated a quarter turn anticlockwise (a y axis' name).
    Up,
}

/// One run placed along the baseline.
struct Piece {
    text: String,
    size: f64,
    /// Distance from the label's start.
    along: f64,
    /// Height of its baseline above the label's, in pixels.
    rise: f64,
}

/// A label laid out at one font size for one backend.
pub(crate) struct Label {
    pieces: Vec<Piece>,
    size: f64,
    width: f64,
    flavor: Flavor,
}

impl Label {
    pub(crate) fn new(markup: &str, size: f64, flavor: Flavor) -> Self {
        let em = flavor.em(size);
        let mut pieces = Vec::new();
        let mut along = 0.0;
        for seg in parse(markup) {
            let s = size * seg.scale();
            // leading spaces as an offset: the SVG would collapse them
            let text = seg.text.trim_start();
            along += flavor.advance(&seg.text[..seg.text.len() - text.len()], s);
            let w = flavor.advance(text, s);
            if !text.is_empty() {
                pieces.push(Piece {
                    text: text.to_string(),
                    size: s,
                    along,
                    rise: seg.rise() * em,
                });
            }
            along += w;
        }
        Label {
            pieces,
            size,
            width: along,
            flavor,
        }
    }

    pub(crate) fn width(&self) -> f64 {
        self.width
    }

    /// Height of plotters' box of one line of text (its anchors' frame).
    pub(crate) fn height(&self) -> f64 {
        self.size / 1.24
    }

    /// Draw at `at` (pixels of `area`), `anchor` saying which point of the
    /// label's box that is, as for plotters' text.
    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        at: (i32, i32),
        anchor: Pos,
        dir: Dir,
        color: &RGBColor,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let start = match anchor.h_pos {
            HPos::Left => 0.0,
            HPos::Center => -self.width / 2.0,
            HPos::Right => -self.width,
        };
        let top = match anchor.v_pos {
            VPos::Top => 0.0,
            VPos::Center => -self.height() / 2.0,
            VPos::Bottom => -self.height(),
        };
        let baseline = top + self.flavor.baseline(self.size);
        for p in &self.pieces {
            // the run's top-left anchor in the label's frame (u along the
            // baseline, v downwards across it), then on the page
            let u = start + p.along;
            let v = baseline - p.rise - self.flavor.baseline(p.size);
            let (x, y, rotation) = match dir {
                Dir::Right => (at.0 as f64 + u, at.1 as f64 + v, FontTransform::None),
                Dir::Up => (at.0 as f64 + v, at.1 as f64 - u, FontTransform::Rotate270),
            };
            let style = TextStyle::from((FONT_FAMILY, p.size).into_font())
                .color(color)
                .pos(Pos::new(HPos::Left, VPos::Top))
                .transform(rotation);
            area.draw_text(&p.text, &style, (x.round() as i32, y.round() as i32))?;
        }
        Ok(())
    }
}

/// `markup` broken at spaces into lines of about `width` characters.
pub(crate) fn wrap(markup: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for w in markup.split_whitespace() {
        if !cur.is_empty() && plain(&cur).chars().count() + plain(w).chars().count() > width {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(w);
    }
    lines.push(cur);
    lines
}

#[cfg(test)]
mod tests {
    use super::Script::{Sub, Sup};
    use super::*;

    fn seg(text: &str, scripts: &[Script]) -> Segment {
        Segment {
            text: text.into(),
            scripts: scripts.to_vec(),
        }
    }

    #[test]
    fn plain_text_is_one_run() {
        let s = "h/W = 0.005, W = 5.08 cm {x} a}";
        assert_eq!(parse(s), vec![seg(s, &[])]);
        assert_eq!(parse(""), vec![]);
    }

    #[test]
    fn single_character_scripts() {
        assert_eq!(
            parse("α_c − 24"),
            vec![seg("α", &[]), seg("c", &[Sub]), seg(" − 24", &[])]
        );
        assert_eq!(
            parse("(h/W)^2/T"),
            vec![seg("(h/W)", &[]), seg("2", &[Sup]), seg("/T", &[])]
        );
        // a script of one character, then the baseline again
        assert_eq!(
            parse("ε^γ'"),
            vec![seg("ε", &[]), seg("γ", &[Sup]), seg("'", &[])]
        );
    }

    #[test]
    fn groups_nest() {
        assert_eq!(parse("ε^{γ'}"), vec![seg("ε", &[]), seg("γ'", &[Sup])]);
        assert_eq!(
            parse("σ_{res}(0)/T"),
            vec![seg("σ", &[]), seg("res", &[Sub]), seg("(0)/T", &[])]
        );
        assert_eq!(
            parse("ε^{δ_W} x"),
            vec![
                seg("ε", &[]),
                seg("δ", &[Sup]),
                seg("W", &[Sup, Sub]),
                seg(" x", &[])
            ]
        );
        // an open group runs to the end; an empty one draws nothing
        assert_eq!(parse("a^{bc"), vec![seg("a", &[]), seg("bc", &[Sup])]);
        assert_eq!(parse("a_{}b"), vec![seg("ab", &[])]);
    }

    #[test]
    fn escapes_and_literal_marks() {
        assert_eq!(parse(r"nt\_boundary"), vec![seg("nt_boundary", &[])]);
        assert_eq!(parse(r"a_\_"), vec![seg("a", &[]), seg("_", &[Sub])]);
        assert_eq!(parse(r"a\\b\{"), vec![seg(r"a\b{", &[])]);
        assert_eq!(parse("x _ y^"), vec![seg("x _ y^", &[])]);
        for s in [r"paper_converged \ ^{x}", "a_b^c{d}", "plain"] {
            assert_eq!(parse(&escape(s)), vec![seg(s, &[])], "{s}");
        }
        assert_eq!(plain("−σ_{res}(0)/T"), "−σres(0)/T");
    }

    #[test]
    fn levels() {
        let sup_sub = seg("W", &[Sup, Sub]);
        assert!((sup_sub.scale() - 0.49).abs() < 0.01);
        let rise = SUP_RISE - SCRIPT_SCALE * SUB_DROP;
        assert!((sup_sub.rise() - rise).abs() < 1e-12);
        assert_eq!(seg("a", &[]).rise(), 0.0);
    }

    #[test]
    fn runs_line_up() {
        super::super::ensure_font().unwrap();
        for flavor in [Flavor::Bitmap, Flavor::Svg] {
            let plain = Label::new("α − 24", 16.0, flavor);
            assert_eq!(plain.pieces.len(), 1);
            let whole = flavor.advance("α − 24", 16.0);
            assert!((plain.width() - whole).abs() < 0.1, "{flavor:?}");
            let l = Label::new("α_c − 24", 16.0, flavor);
            let [a, c, rest] = &l.pieces[..] else {
                panic!("three runs")
            };
            assert_eq!((a.along, rest.text.as_str()), (0.0, "− 24"));
            assert!((c.along - flavor.advance("α", 16.0)).abs() < 1e-9);
            assert!(c.size < a.size && c.rise < 0.0);
            // the space before the minus is an offset, not drawn
            let space = flavor.advance(" ", 16.0);
            let after_c = c.along + flavor.advance("c", c.size);
            assert!((rest.along - after_c - space).abs() < 1e-9);
        }
    }

    #[test]
    fn wraps_on_visible_length() {
        assert_eq!(wrap("a_{bcd} e f", 5), vec!["a_{bcd} e", "f"]);
        assert_eq!(wrap("", 5), vec![""]);
    }
}
