//! Multi-panel figures (SPLASH's multiplot): several maps tiled on one page with one colour bar
//! that they all share, e.g. gas and dust side by side, or one render at several times. Tiles
//! touch, as SPLASH tiles them: tick labels only along the bottom row and the left column, each
//! panel's time at its top left and its label at its top right.

use crate::colour::ColourScale;
use crate::error::{RenderError, Result};
use crate::grid::Grid;
use crate::plot::{Annotation, BLACK, Style, WHITE, axes_with, colour_bar, frame, linear_ticks};
use crate::plot::{outlined, paint};
use crate::text::measure;
use image::{Rgb, RgbImage};

/// One map of a multi-panel figure: its grid, and its labels (axis labels, time, and the title
/// shown inside the panel). The colour bar takes the first panel's bar label.
pub struct Panel<'a> {
    pub grid: &'a Grid,
    pub annotation: &'a Annotation,
}

/// Where a multi-panel figure's parts were drawn (pixel rectangles [x0, y0, x1, y1), y down).
#[derive(Clone, Debug, PartialEq)]
pub struct PanelLayout {
    pub width: u32,
    pub height: u32,
    /// One rectangle per panel, in the order given: across, then down.
    pub maps: Vec<[u32; 4]>,
    pub bar: [u32; 4],
    pub limits: (f64, f64),
}

/// Tiles `panels` `columns` across (rows as many as needed) in a figure `width` px wide, each
/// coloured by `colours` between the same limits (`colours`' own, resolved on the first panel
/// where they are not fixed), with one colour bar. The panels' aspect ratio is the first's.
pub fn panels(
    panels: &[Panel],
    colours: &ColourScale,
    columns: usize,
    width: u32,
) -> Result<(RgbImage, PanelLayout)> {
    let Some(first) = panels.first() else {
        return Err(RenderError::BadOption(
            "a figure needs at least one panel".into(),
        ));
    };
    if !(200..=20000).contains(&width) {
        return Err(RenderError::BadOption(format!(
            "figure width {width} px must be 200 to 20000"
        )));
    }
    let n = panels.len();
    let columns = columns.clamp(1, n);
    let rows = n.div_ceil(columns);
    let (lo, hi) = colours.resolve(first.grid)?;
    let st = Style::for_width(width);
    let s = st.s;
    let (left, right, top, bottom) = (
        (95.0 * s) as i64,
        (150.0 * s) as i64,
        (18.0 * s) as i64,
        (70.0 * s) as i64,
    );
    let pw = (width as i64 - left - right) / columns as i64;
    if pw < 16 {
        return Err(RenderError::BadOption(format!(
            "{columns} panels across do not fit in {width} px"
        )));
    }
    let g = first.grid;
    let aspect = (g.y_range[1] - g.y_range[0]) / (g.x_range[1] - g.x_range[0]);
    let ph = ((pw as f64 * aspect).round() as i64).clamp(pw / 8, pw * 4);
    let height = top + rows as i64 * ph + bottom;
    let mut img = RgbImage::from_pixel(width, height as u32, Rgb(WHITE));
    let mut maps = Vec::with_capacity(n);
    for (k, p) in panels.iter().enumerate() {
        let (col, row) = ((k % columns) as i64, (k / columns) as i64);
        let rect = [
            left + col * pw,
            top + row * ph,
            left + (col + 1) * pw,
            top + (row + 1) * ph,
        ];
        paint(&mut img, rect, p.grid, colours, lo, hi);
        maps.push(rect);
    }
    for (k, p) in panels.iter().enumerate() {
        let rect = maps[k];
        let (col, row) = (k % columns, k / columns);
        frame(&mut img, rect, st.line, BLACK);
        // Labels on the outer edges only; ticks at an edge another panel touches are left out.
        let bottom_of_column = k + columns >= n;
        let keep = |f: f64, low_shared: bool, high_shared: bool| {
            !(low_shared && f < 0.03 || high_shared && f > 0.97)
        };
        let xticks: Vec<(f64, String)> = if bottom_of_column {
            linear_ticks(p.grid.x_range)
                .into_iter()
                .filter(|(f, _)| keep(*f, col > 0, col + 1 < columns && k + 1 < n))
                .collect()
        } else {
            Vec::new()
        };
        let yticks: Vec<(f64, String)> = if col == 0 {
            linear_ticks(p.grid.y_range)
                .into_iter()
                .filter(|(f, _)| keep(*f, row + 1 < rows, row > 0))
                .collect()
        } else {
            Vec::new()
        };
        let ann = Annotation {
            x_label: if bottom_of_column {
                p.annotation.x_label.clone()
            } else {
                String::new()
            },
            y_label: if col == 0 {
                p.annotation.y_label.clone()
            } else {
                String::new()
            },
            title: String::new(),
            ..p.annotation.clone()
        };
        axes_with(&mut img, &st, rect, &xticks, &yticks, &ann);
        if let Some(text) = p.annotation.time_text() {
            outlined(
                &mut img,
                &text,
                rect[0] as f32 + 10.0 * s,
                rect[1] as f32 + 8.0 * s,
                st.label_font,
                s,
            );
        }
        if !p.annotation.title.is_empty() {
            let (w, _) = measure(&p.annotation.title, st.label_font);
            outlined(
                &mut img,
                &p.annotation.title,
                rect[2] as f32 - 10.0 * s - w,
                rect[1] as f32 + 8.0 * s,
                st.label_font,
                s,
            );
        }
    }
    let span = [left + columns as i64 * pw, top, top + rows as i64 * ph];
    let bar = colour_bar(
        &mut img,
        &st,
        span,
        colours,
        (lo, hi),
        &first.annotation.bar_label,
    );
    let layout = PanelLayout {
        width,
        height: height as u32,
        maps: maps.iter().map(|r| r.map(|v| v as u32)).collect(),
        bar: bar.map(|v| v as u32),
        limits: (lo, hi),
    };
    Ok((img, layout))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::Limits;

    fn ramp(scale: f64) -> Grid {
        let mut g = Grid {
            width: 32,
            height: 32,
            x_range: [0.0, 1.0],
            y_range: [0.0, 1.0],
            data: vec![0.0; 32 * 32],
        };
        for j in 0..32 {
            for i in 0..32 {
                g.data[j * 32 + i] = scale * (i + j) as f64;
            }
        }
        g
    }

    #[test]
    fn panels_share_one_colour_scale_and_tile_across_then_down() {
        let (a, b) = (ramp(1.0), ramp(0.5));
        let ann = Annotation::new("x", "y", "value");
        let colours = ColourScale::named("viridis")
            .unwrap()
            .with_limits(Limits::Fixed(0.0, 62.0));
        let list: Vec<Panel> = [&a, &b, &a]
            .iter()
            .map(|g| Panel {
                grid: g,
                annotation: &ann,
            })
            .collect();
        let (img, layout) = panels(&list, &colours, 2, 900).unwrap();
        assert_eq!(layout.maps.len(), 3);
        let [m0, m1, m2] = [layout.maps[0], layout.maps[1], layout.maps[2]];
        // Across, then down; panels touch.
        assert_eq!((m1[0], m1[1]), (m0[2], m0[1]));
        assert_eq!((m2[0], m2[1]), (m0[0], m0[3]));
        // The same grid looks the same in any panel; half the values, a different colour.
        let at = |r: [u32; 4], fx: f64, fy: f64| {
            let x = r[0] + ((r[2] - r[0]) as f64 * fx) as u32;
            let y = r[1] + ((r[3] - r[1]) as f64 * fy) as u32;
            img.get_pixel(x, y).0
        };
        assert_eq!(at(m0, 0.7, 0.3), at(m2, 0.7, 0.3));
        assert_ne!(at(m0, 0.7, 0.3), at(m1, 0.7, 0.3));
        // Panel 1's top-right value (62 × 0.5 = 31) has panel 0's colour at its middle.
        assert_eq!(at(m1, 0.97, 0.03), at(m0, 0.5, 0.5));
        // One bar, right of the panels, over both rows.
        assert!(layout.bar[0] > m1[2]);
        assert_eq!((layout.bar[1], layout.bar[3]), (m0[1], m2[3]));
    }
}
