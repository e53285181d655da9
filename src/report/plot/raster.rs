//! The PNG, anti-aliased: plotters' bitmap backend draws lines, dashes and
//! marker edges without anti-aliasing, so a figure is drawn [`SUPERSAMPLE`]
//! times larger into a buffer (every size scaled, `draw::Ink`), averaged
//! down over `SUPERSAMPLE × SUPERSAMPLE` boxes, and written by plotters'
//! own PNG encoder. Integer arithmetic throughout: the same figure gives
//! the same bytes.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{PResult, PlotError};

/// Pixels drawn per pixel of the PNG, along each axis.
pub(super) const SUPERSAMPLE: u32 = 3;

/// Draw with `draw` at [`SUPERSAMPLE`] times `size` and write the PNG of
/// `size` to `path`.
pub(super) fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> PResult,
) -> PResult {
    let s = SUPERSAMPLE;
    let big = (size.0 * s, size.1 * s);
    let mut buf = vec![0u8; 3 * big.0 as usize * big.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, big).into_drawing_area();
        draw(&root)?;
    }
    let small = box_filter(&buf, big, s);
    let mut png = BitMapBackend::new(path, size);
    let fail = |e: &dyn std::fmt::Display| PlotError(format!("{}: {e}", path.display()));
    png.blit_bitmap((0, 0), size, &small)
        .map_err(|e| fail(&e))?;
    png.present().map_err(|e| fail(&e))
}

/// The RGB image `src` of `size`, each `s × s` box averaged into one pixel
/// (rounded to nearest).
fn box_filter(src: &[u8], size: (u32, u32), s: u32) -> Vec<u8> {
    let (w, s) = (size.0 as usize, s as usize);
    let (ow, oh) = (w / s, size.1 as usize / s);
    let n = (s * s) as u32;
    let mut out = vec![0u8; 3 * ow * oh];
    let mut sums = vec![0u32; 3 * ow];
    for oy in 0..oh {
        sums.iter_mut().for_each(|v| *v = 0);
        for row in src[3 * w * s * oy..].chunks(3 * w).take(s) {
            for (x, px) in row[..3 * ow * s].chunks(3).enumerate() {
                let o = 3 * (x / s);
                for c in 0..3 {
                    sums[o + c] += px[c] as u32;
                }
            }
        }
        for (dst, &sum) in out[3 * ow * oy..3 * ow * (oy + 1)].iter_mut().zip(&sums) {
            *dst = ((sum + n / 2) / n) as u8;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::box_filter;

    #[test]
    fn boxes_average_to_nearest() {
        // 4 x 2 pixels, two 2 x 2 boxes: black and white, and a grey mix
        let px = |v: u8| [v, v, v];
        let rows = [
            [px(0), px(255), px(10), px(20)],
            [px(255), px(0), px(30), px(41)],
        ];
        let src: Vec<u8> = rows.iter().flatten().flatten().copied().collect();
        let out = box_filter(&src, (4, 2), 2);
        // (510 + 2) / 4 = 128, (101 + 2) / 4 = 25
        assert_eq!(out, [128, 128, 128, 25, 25, 25]);
    }
}
