//! Publication figures: the map in a frame with ticks, tick labels and axis labels, a colour bar
//! with its own ticks and label, and a time legend; and line/point plots of 1D data against x
//! with an optional analytic curve and its L1 error. Every size scales with the figure width
//! (the reference is 800 px), so 800 px and 2000 px figures look alike.

use crate::colour::{ColourScale, Scale};
use crate::error::{RenderError, Result};
use crate::grid::Grid;
use crate::output::{write_npy, write_png};
use crate::text::{Anchor, blend, draw, measure, power_of_ten};
use image::{Rgb, RgbImage};
use std::path::Path;

pub(crate) const BLACK: [u8; 3] = [0, 0, 0];
pub(crate) const WHITE: [u8; 3] = [255, 255, 255];

/// Labels of a figure. Empty strings are left out.
#[derive(Clone, Debug, Default)]
pub struct Annotation {
    pub x_label: String,
    pub y_label: String,
    /// Colour-bar label, e.g. "column density [g cm⁻²]".
    pub bar_label: String,
    /// Simulation time shown as "t = 0.20" (with `time_decimals` decimals).
    pub time: Option<f64>,
    pub time_decimals: usize,
    /// The clock's name in that legend: "t" where empty; "z" (redshift) for cosmological runs.
    pub time_name: &'static str,
    pub title: String,
}

impl Annotation {
    pub fn new(x_label: &str, y_label: &str, bar_label: &str) -> Self {
        Annotation {
            x_label: x_label.into(),
            y_label: y_label.into(),
            bar_label: bar_label.into(),
            time: None,
            time_decimals: 2,
            time_name: "t",
            title: String::new(),
        }
    }

    /// "t = 0.20" (or "z = 2.00"), where a time is set.
    pub fn time_text(&self) -> Option<String> {
        let name = if self.time_name.is_empty() {
            "t"
        } else {
            self.time_name
        };
        self.time
            .map(|t| format!("{name} = {t:.*}", self.time_decimals))
    }
    pub fn with_time(mut self, t: f64) -> Self {
        self.time = Some(t);
        self
    }
}

/// Where things were drawn (pixel rectangles [x0, y0, x1, y1), y down) and the colour limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub width: u32,
    pub height: u32,
    pub map: [u32; 4],
    pub bar: [u32; 4],
    pub limits: (f64, f64),
}

/// Sizes derived from the figure width.
pub(crate) struct Style {
    pub(crate) s: f32,
    pub(crate) tick_font: f32,
    pub(crate) label_font: f32,
    pub(crate) line: i64,
    pub(crate) tick_len: i64,
}

impl Style {
    pub(crate) fn for_width(w: u32) -> Style {
        let s = w as f32 / 800.0;
        Style {
            s,
            tick_font: 15.0 * s,
            label_font: 18.0 * s,
            line: (1.25 * s).round().max(1.0) as i64,
            tick_len: (6.0 * s).round().max(2.0) as i64,
        }
    }
}

/// "Nice" tick values covering [lo, hi]: steps of 1, 2, 2.5 or 5 × 10^k, about `n` of them.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 || span.is_infinite() {
        return (vec![lo], 1.0);
    }
    let raw = span / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    ((first..=last).map(|k| k as f64 * step).collect(), step)
}

/// A tick label for `v` on a scale with tick spacing `step` (matplotlib-like: a true minus sign,
/// no "-0", scientific notation for very large or small numbers).
pub fn tick_label(v: f64, step: f64) -> String {
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    let big = v.abs().max(step);
    let s = if big >= 1e5 || step < 1e-4 {
        let e = v.abs().log10().floor() as i32;
        if v == 0.0 {
            "0".to_string()
        } else {
            let m = v / 10f64.powi(e);
            let digits = ((step / 10f64.powi(e)).log10().floor() as i32)
                .clamp(-3, 0)
                .unsigned_abs();
            format!("{m:.*}×{}", digits as usize, power_of_ten(e))
        }
    } else {
        let mut d = (-(step.log10().floor()) as i32).max(0) as usize;
        // 2.5 × 10^k steps need one more digit.
        if ((step / 10f64.powi(-(d as i32))) - 2.5).abs() < 1e-9 {
            d += 1;
        }
        format!("{v:.d$}")
    };
    s.replace('-', "\u{2212}")
}

pub(crate) fn fill_rect(img: &mut RgbImage, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
    for y in y0.max(0)..y1.min(img.height() as i64) {
        for x in x0.max(0)..x1.min(img.width() as i64) {
            img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }
}

/// A frame of width `lw` just outside [x0, x1) × [y0, y1).
pub(crate) fn frame(img: &mut RgbImage, r: [i64; 4], lw: i64, c: [u8; 3]) {
    let [x0, y0, x1, y1] = r;
    fill_rect(img, x0 - lw, y0 - lw, x1 + lw, y0, c);
    fill_rect(img, x0 - lw, y1, x1 + lw, y1 + lw, c);
    fill_rect(img, x0 - lw, y0, x0, y1, c);
    fill_rect(img, x1, y0, x1 + lw, y1, c);
}

/// Ticks and labels along the bottom (x) and left (y) edges of the plot rectangle `r` for data
/// ranges `xr`, `yr`.
fn axes(img: &mut RgbImage, st: &Style, r: [i64; 4], xr: [f64; 2], yr: [f64; 2], ann: &Annotation) {
    axes_with(img, st, r, &linear_ticks(xr), &linear_ticks(yr), ann)
}

/// Ticks of a linear axis over `range`: (fraction along the axis, label).
pub(crate) fn linear_ticks(range: [f64; 2]) -> Vec<(f64, String)> {
    let (ticks, step) = nice_ticks(range[0], range[1], 6);
    ticks
        .into_iter()
        .map(|v| ((v - range[0]) / (range[1] - range[0]), tick_label(v, step)))
        .collect()
}

/// Ticks of a logarithmic axis whose `range` is in log10: every decade (every second or third
/// when there are many), labelled 10ⁿ; with less than a decade, 2× and 5× as well.
fn log_ticks(range: [f64; 2]) -> Vec<(f64, String)> {
    let (lo, hi) = (range[0], range[1]);
    let frac = |v: f64| (v - lo) / (hi - lo);
    let decades = (hi - lo).max(1e-9);
    let every = if decades > 12.0 {
        3
    } else if decades > 7.0 {
        2
    } else {
        1
    };
    let mut out = Vec::new();
    for e in (lo.ceil() as i32)..=(hi.floor() as i32) {
        if e.rem_euclid(every) == 0 {
            out.push((frac(e as f64), power_of_ten(e)));
        }
    }
    if decades < 2.0 {
        for e in (lo.floor() as i32)..=(hi.ceil() as i32) {
            for m in [2.0f64, 5.0] {
                let v = e as f64 + m.log10();
                if v >= lo && v <= hi {
                    out.push((frac(v), format!("{}×{}", m, power_of_ten(e))));
                }
            }
        }
    }
    out
}

/// Ticks (fraction along each axis, label), axis labels and title around the plot area `r`.
pub(crate) fn axes_with(
    img: &mut RgbImage,
    st: &Style,
    r: [i64; 4],
    xticks: &[(f64, String)],
    yticks: &[(f64, String)],
    ann: &Annotation,
) {
    let [x0, y0, x1, y1] = r;
    let (pw, ph) = ((x1 - x0) as f64, (y1 - y0) as f64);
    for (f, label) in xticks {
        let px = (x0 as f64 + f * pw).round() as i64;
        fill_rect(
            img,
            px - st.line / 2,
            y1 + st.line,
            px - st.line / 2 + st.line,
            y1 + st.line + st.tick_len,
            BLACK,
        );
        let y = (y1 + st.line + st.tick_len) as f32 + 3.0 * st.s;
        draw(
            img,
            label,
            px as f32,
            y,
            st.tick_font,
            BLACK,
            Anchor::At(1, 0),
            false,
        );
    }
    let mut widest: f32 = 0.0;
    for (f, label) in yticks {
        let py = (y1 as f64 - f * ph).round() as i64;
        fill_rect(
            img,
            x0 - st.line - st.tick_len,
            py - st.line / 2,
            x0 - st.line,
            py - st.line / 2 + st.line,
            BLACK,
        );
        widest = widest.max(measure(label, st.tick_font).0);
        let x = (x0 - st.line - st.tick_len) as f32 - 4.0 * st.s;
        draw(
            img,
            label,
            x,
            py as f32,
            st.tick_font,
            BLACK,
            Anchor::At(2, 1),
            false,
        );
    }
    let (_, th) = measure("0", st.tick_font);
    if !ann.x_label.is_empty() {
        let y = (y1 + st.line + st.tick_len) as f32 + 3.0 * st.s + th + 4.0 * st.s;
        draw(
            img,
            &ann.x_label,
            (x0 + x1) as f32 / 2.0,
            y,
            st.label_font,
            BLACK,
            Anchor::At(1, 0),
            false,
        );
    }
    if !ann.y_label.is_empty() {
        let x = (x0 - st.line - st.tick_len) as f32 - 8.0 * st.s - widest;
        draw(
            img,
            &ann.y_label,
            x,
            (y0 + y1) as f32 / 2.0,
            st.label_font,
            BLACK,
            Anchor::At(2, 1),
            true,
        );
    }
    if !ann.title.is_empty() {
        draw(
            img,
            &ann.title,
            (x0 + x1) as f32 / 2.0,
            y0 as f32 - 8.0 * st.s,
            st.label_font,
            BLACK,
            Anchor::At(1, 2),
            false,
        );
    }
}

/// Text with a one-pixel dark outline, readable on any part of a map.
pub(crate) fn outlined(img: &mut RgbImage, text: &str, x: f32, y: f32, size: f32, s: f32) {
    let o = (1.2 * s).max(1.0);
    for (dx, dy) in [
        (-o, 0.0),
        (o, 0.0),
        (0.0, -o),
        (0.0, o),
        (-o, -o),
        (o, o),
        (-o, o),
        (o, -o),
    ] {
        draw(
            img,
            text,
            x + dx,
            y + dy,
            size,
            BLACK,
            Anchor::At(0, 0),
            false,
        );
    }
    draw(img, text, x, y, size, WHITE, Anchor::At(0, 0), false);
}

/// The map into pixel rectangle `rect` of `img`, nearest grid cell per pixel: each cell's
/// colour computed once.
pub(crate) fn paint(
    img: &mut RgbImage,
    rect: [i64; 4],
    grid: &Grid,
    colours: &ColourScale,
    lo: f64,
    hi: f64,
) {
    let [left, top, right, bottom] = rect;
    let (mw, mh) = (right - left, bottom - top);
    let colour = colours.colourer(lo, hi);
    let cells: Vec<[u8; 3]> = grid.data.iter().map(|&v| colour(v)).collect();
    let columns: Vec<usize> = (0..mw)
        .map(|px| {
            (((px as f64 + 0.5) / mw as f64 * grid.width as f64) as usize).min(grid.width - 1)
        })
        .collect();
    for py in 0..mh {
        let j = grid.height - 1 - ((py as f64 + 0.5) / mh as f64 * grid.height as f64) as usize;
        let row = &cells[j * grid.width..(j + 1) * grid.width];
        for (px, &i) in columns.iter().enumerate() {
            img.put_pixel((left + px as i64) as u32, (top + py) as u32, Rgb(row[i]));
        }
    }
}

/// A colour bar right of `at` = [x, top, bottom] (the maps' right edge and height), with its
/// ticks and label: bottom row the lower limit, top row the upper. Returns its rectangle.
pub(crate) fn colour_bar(
    img: &mut RgbImage,
    st: &Style,
    at: [i64; 3],
    colours: &ColourScale,
    (lo, hi): (f64, f64),
    label: &str,
) -> [i64; 4] {
    let s = st.s;
    let [x, top, bottom] = at;
    let mh = bottom - top;
    // Colour bar: bottom row = lower limit, top row = upper limit.
    let bx0 = x + (18.0 * s) as i64;
    let bx1 = bx0 + (22.0 * s) as i64;
    let bar = [bx0, top, bx1, top + mh];
    for py in 0..mh {
        let t = (mh - 1 - py) as f64 / (mh - 1).max(1) as f64;
        fill_rect(img, bx0, top + py, bx1, top + py + 1, colours.colour_at(t));
    }
    frame(img, bar, st.line, BLACK);
    let pos = |v: f64| colours.position(v, lo, hi);
    let mut ticks: Vec<(f64, String)> = Vec::new();
    if colours.scale == Scale::Log {
        let (a, b) = (lo.log10().ceil() as i32, hi.log10().floor() as i32);
        if b - a >= 1 {
            let every = ((b - a) as usize).div_ceil(7).max(1) as i32;
            ticks = (a..=b)
                .filter(|e| (e - a) % every == 0)
                .map(|e| (10f64.powi(e), power_of_ten(e)))
                .collect();
        }
    }
    if ticks.is_empty() {
        let (tv, step) = nice_ticks(lo, hi, 6);
        ticks = tv
            .into_iter()
            .filter(|&v| pos(v).is_some())
            .map(|v| (v, tick_label(v, step)))
            .collect();
    }
    // Log scale over a few decades: unlabelled minor ticks at 2–9 × 10^k, as matplotlib draws.
    if colours.scale == Scale::Log && (hi / lo).log10() <= 5.0 {
        let minor = (st.tick_len as f64 * 0.55).round().max(1.0) as i64;
        for e in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
            for m in 2..=9 {
                let v = m as f64 * 10f64.powi(e);
                if v < lo || v > hi {
                    continue;
                }
                let Some(t) = pos(v) else { continue };
                let py = ((top + mh - 1) as f64 - t * (mh - 1) as f64).round() as i64;
                let x0 = bx1 + st.line;
                fill_rect(
                    img,
                    x0,
                    py - st.line / 2,
                    x0 + minor,
                    py - st.line / 2 + st.line,
                    BLACK,
                );
            }
        }
    }
    let mut widest: f32 = 0.0;
    for (v, label) in ticks {
        let Some(t) = pos(v) else { continue };
        let py = (top + mh - 1) as f64 - t * (mh - 1) as f64;
        let py = py.round() as i64;
        fill_rect(
            img,
            bx1 + st.line,
            py - st.line / 2,
            bx1 + st.line + st.tick_len,
            py - st.line / 2 + st.line,
            BLACK,
        );
        let x = (bx1 + st.line + st.tick_len) as f32 + 4.0 * s;
        widest = widest.max(measure(&label, st.tick_font).0);
        draw(
            img,
            &label,
            x,
            py as f32,
            st.tick_font,
            BLACK,
            Anchor::At(0, 1),
            false,
        );
    }
    if !label.is_empty() {
        let x = (bx1 + st.line + st.tick_len) as f32 + 10.0 * s + widest;
        draw(
            img,
            label,
            x,
            (top + top + mh) as f32 / 2.0,
            st.label_font,
            BLACK,
            Anchor::At(0, 1),
            true,
        );
    }
    bar
}

/// The map with a frame, ticks and labels, a colour bar and the time: a publication figure
/// `width` pixels wide (its height follows from the map's aspect ratio).
pub fn figure(
    grid: &Grid,
    colours: &ColourScale,
    ann: &Annotation,
    width: u32,
) -> Result<(RgbImage, Layout)> {
    if !(200..=20000).contains(&width) {
        return Err(RenderError::BadOption(format!(
            "figure width {width} px must be 200 to 20000"
        )));
    }
    let (lo, hi) = colours.resolve(grid)?;
    let st = Style::for_width(width);
    let s = st.s;
    let left = (95.0 * s) as i64;
    let right = (150.0 * s) as i64;
    let top = if ann.title.is_empty() {
        (18.0 * s) as i64
    } else {
        (45.0 * s) as i64
    };
    let bottom = (70.0 * s) as i64;
    let mw = width as i64 - left - right;
    let aspect = (grid.y_range[1] - grid.y_range[0]) / (grid.x_range[1] - grid.x_range[0]);
    let mh = ((mw as f64 * aspect).round() as i64).clamp(mw / 8, mw * 4);
    let height = top + mh + bottom;
    let mut img = RgbImage::from_pixel(width, height as u32, Rgb(WHITE));
    let map = [left, top, left + mw, top + mh];

    paint(&mut img, map, grid, colours, lo, hi);
    frame(&mut img, map, st.line, BLACK);
    axes(&mut img, &st, map, grid.x_range, grid.y_range, ann);
    if let Some(text) = ann.time_text() {
        outlined(
            &mut img,
            &text,
            (left as f32) + 10.0 * s,
            top as f32 + 8.0 * s,
            st.label_font,
            s,
        );
    }
    let bar = colour_bar(
        &mut img,
        &st,
        [left + mw, top, top + mh],
        colours,
        (lo, hi),
        &ann.bar_label,
    );
    let layout = Layout {
        width,
        height: height as u32,
        map: map.map(|v| v as u32),
        bar: bar.map(|v| v as u32),
        limits: (lo, hi),
    };
    Ok((img, layout))
}

/// A point marked on a map (a sink particle, as SPLASH marks them): its position in the map's
/// coordinates and a radius in the same units (drawn at least a few pixels wide).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
}

/// Draws `markers` onto the map occupying pixel rectangle `rect` ([x0, y0, x1, y1), y down) of
/// `img`, whose data ranges are the grid's: a filled black dot with a white rim (it shows on dark
/// and bright maps alike) and, where the marker's radius is wider than the dot, a thin white
/// circle of that radius (a sink's accretion radius), so the map inside stays visible. Markers
/// outside the map are left out.
pub fn mark(img: &mut RgbImage, rect: [u32; 4], grid: &Grid, markers: &[Marker]) {
    let [x0, y0, x1, y1] = rect.map(f64::from);
    let (sx, sy) = (
        (x1 - x0) / (grid.x_range[1] - grid.x_range[0]),
        (y1 - y0) / (grid.y_range[1] - grid.y_range[0]),
    );
    let smallest = (img.width() as f64 / 800.0 * 3.5).max(2.0);
    for m in markers {
        let cx = x0 + (m.x - grid.x_range[0]) * sx;
        let cy = y1 - (m.y - grid.y_range[0]) * sy;
        if !(cx >= x0 && cx < x1 && cy >= y0 && cy < y1) {
            continue;
        }
        let r = m.radius * sx.min(sy);
        if r > 1.5 * smallest {
            let steps = (2.0 * std::f64::consts::PI * r).ceil().max(16.0) as usize;
            let w = (0.25 * smallest).max(0.6);
            for k in 0..steps {
                let t = 2.0 * std::f64::consts::PI * k as f64 / steps as f64;
                let (x, y) = (cx + r * t.cos(), cy + r * t.sin());
                if x >= x0 && x < x1 && y >= y0 && y < y1 {
                    disc(img, x, y, w, WHITE);
                }
            }
        }
        disc(img, cx, cy, smallest * 1.4, WHITE);
        disc(img, cx, cy, smallest, BLACK);
    }
}

/// The map alone, one pixel per grid cell (for movies).
pub fn bare(grid: &Grid, colours: &ColourScale) -> Result<RgbImage> {
    Ok(colours.to_image(grid)?.0)
}

/// Write `png` (a figure `width` px wide, or the bare map if `width` is None) and the raw grid as
/// .npy beside it (same name, extension .npy). Both atomically.
pub fn save(
    png: impl AsRef<Path>,
    grid: &Grid,
    colours: &ColourScale,
    ann: &Annotation,
    width: Option<u32>,
) -> Result<Option<Layout>> {
    let png = png.as_ref();
    let (img, layout) = match width {
        Some(w) => {
            let (img, l) = figure(grid, colours, ann, w)?;
            (img, Some(l))
        }
        None => (bare(grid, colours)?, None),
    };
    write_png(png, &img)?;
    write_npy(png.with_extension("npy"), grid)?;
    Ok(layout)
}

/// How 1D data are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style1D {
    #[default]
    Points,
    Line,
}

/// A plot of a quantity against x for 1D data, optionally against an analytic curve.
pub struct LinePlot<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub style: Style1D,
    /// The analytic solution, drawn as a line; the L1 error ([`l1_error`]) is shown.
    pub exact: Option<&'a dyn Fn(f64) -> f64>,
    pub annotation: Annotation,
}

/// The L1 error relative to the curve's largest value, Σ |y_b − f(x_b)| / (N max_b |f(x_b)|)
/// (Phasma's one definition of an L1 norm); the plain mean where the curve is zero throughout.
pub fn l1_error(x: &[f64], y: &[f64], f: &dyn Fn(f64) -> f64) -> f64 {
    let (mut sum, mut largest) = (0.0, 0.0f64);
    for (&x, &y) in x.iter().zip(y) {
        let e = f(x);
        sum += (y - e).abs();
        largest = largest.max(e.abs());
    }
    let mean = sum / x.len().max(1) as f64;
    if largest > 0.0 { mean / largest } else { mean }
}

/// One arrow of a vector plot, in the map's data coordinates: its centre and its vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrow {
    pub x: f64,
    pub y: f64,
    pub dx: f64,
    pub dy: f64,
}

/// Draws a vector plot onto the map occupying pixel rectangle `rect` ([x0, y0, x1, y1), y down)
/// of `img`, whose data ranges are `grid`'s: each arrow centred on its point, the longest
/// `longest` pixels long and the others in proportion (as SPLASH draws them), in white with a
/// dark edge so that they show on any colour map; and a legend arrow of the largest magnitude in
/// the map's lower right corner, labelled with it.
pub fn arrows(img: &mut RgbImage, rect: [u32; 4], grid: &Grid, arrows: &[Arrow], longest: f64) {
    let largest = arrows.iter().map(|a| a.dx.hypot(a.dy)).fold(0.0, f64::max);
    if !(largest > 0.0 && largest.is_finite()) {
        return;
    }
    let [x0, y0, x1, y1] = rect.map(f64::from);
    let (sx, sy) = (
        (x1 - x0) / (grid.x_range[1] - grid.x_range[0]),
        (y1 - y0) / (grid.y_range[1] - grid.y_range[0]),
    );
    let s = (img.width() as f64 / 800.0).max(0.5);
    let width = (1.6 * s).max(1.0);
    let clip = rect.map(i64::from);
    let per_unit = longest / largest;
    let one = |img: &mut RgbImage, cx: f64, cy: f64, dx: f64, dy: f64, w: f64, c: [u8; 3]| {
        // Pixel coordinates, y down; the head at the tip, its barbs 30° either side.
        let (ux, uy) = (dx * per_unit, -dy * per_unit);
        let (a, b) = (
            (cx - 0.5 * ux, cy - 0.5 * uy),
            (cx + 0.5 * ux, cy + 0.5 * uy),
        );
        let len = ux.hypot(uy);
        if len < 0.5 {
            return;
        }
        let head = (0.3 * len).max(3.0 * s).min(len);
        let (ex, ey) = (ux / len, uy / len);
        segment(img, a, b, w, c, clip);
        for turn in [std::f64::consts::FRAC_PI_6, -std::f64::consts::FRAC_PI_6] {
            let (cs, sn) = (turn.cos(), turn.sin());
            let (hx, hy) = (-(ex * cs - ey * sn), -(ex * sn + ey * cs));
            segment(img, b, (b.0 + head * hx, b.1 + head * hy), w, c, clip);
        }
    };
    // The legend (an arrow of the largest magnitude, and its value) in the lower right corner,
    // on a darkened patch that the map's own arrows leave free.
    let (lx, ly) = (x1 - 10.0 * s - 0.5 * longest, y1 - 14.0 * s);
    let label = format!("{largest:.3}");
    let font = (13.0 * s) as f32;
    let text_x = (lx - 0.5 * longest) as f32 - 8.0 * s as f32 - 0.6 * font * label.len() as f32;
    let patch = [
        (f64::from(text_x) - 5.0 * s).max(x0),
        (ly - 1.4 * f64::from(font)).max(y0),
        x1,
        y1,
    ];
    let in_patch = |x: f64, y: f64| x >= patch[0] && x < patch[2] && y >= patch[1] && y < patch[3];
    for y in patch[1] as i64..patch[3] as i64 {
        for x in patch[0] as i64..patch[2] as i64 {
            blend(img, x, y, BLACK, 0.45);
        }
    }
    for pass in [(width + 2.0 * s, BLACK), (width, WHITE)] {
        for a in arrows {
            let (cx, cy) = (
                x0 + (a.x - grid.x_range[0]) * sx,
                y1 - (a.y - grid.y_range[0]) * sy,
            );
            let (hx, hy) = (0.5 * a.dx * per_unit, -0.5 * a.dy * per_unit);
            if ![(cx, cy), (cx - hx, cy - hy), (cx + hx, cy + hy)]
                .iter()
                .any(|&(x, y)| in_patch(x, y))
            {
                one(img, cx, cy, a.dx, a.dy, pass.0, pass.1);
            }
        }
    }
    for pass in [(width + 2.0 * s, BLACK), (width, WHITE)] {
        one(img, lx, ly, largest, 0.0, pass.0, pass.1);
    }
    outlined(
        img,
        &label,
        text_x,
        (ly - 0.6 * f64::from(font)) as f32,
        font,
        s as f32,
    );
}

/// Draws contour lines of `field` at `levels` onto the map occupying pixel rectangle `rect` of
/// `img` (the field's data ranges spanning the rectangle), by marching squares between pixel
/// centres with linear interpolation along the edges; a saddle is resolved by the mean of its
/// four corners. Lines are dark, with a light edge, so that they show on any colour map.
pub fn contours(img: &mut RgbImage, rect: [u32; 4], field: &Grid, levels: &[f64]) {
    let [x0, y0, x1, y1] = rect.map(f64::from);
    let (w, h) = (field.width, field.height);
    if w < 2 || h < 2 {
        return;
    }
    let px = |i: f64| x0 + (i + 0.5) / w as f64 * (x1 - x0);
    let py = |j: f64| y1 - (j + 0.5) / h as f64 * (y1 - y0);
    let s = (img.width() as f64 / 800.0).max(0.5);
    let clip = rect.map(i64::from);
    let mut lines: Vec<((f64, f64), (f64, f64))> = Vec::new();
    for &level in levels.iter().filter(|l| l.is_finite()) {
        for j in 0..h - 1 {
            for i in 0..w - 1 {
                // Corners counter-clockwise from the lower left.
                let c = [
                    field.at(i, j),
                    field.at(i + 1, j),
                    field.at(i + 1, j + 1),
                    field.at(i, j + 1),
                ];
                if c.iter().any(|v| !v.is_finite()) {
                    continue;
                }
                let above: [bool; 4] = c.map(|v| v >= level);
                let case = above
                    .iter()
                    .enumerate()
                    .fold(0, |k, (b, &a)| k | (usize::from(a) << b));
                if case == 0 || case == 15 {
                    continue;
                }
                let corner = |k: usize| -> (f64, f64) {
                    match k {
                        0 => (i as f64, j as f64),
                        1 => (i as f64 + 1.0, j as f64),
                        2 => (i as f64 + 1.0, j as f64 + 1.0),
                        _ => (i as f64, j as f64 + 1.0),
                    }
                };
                // The crossing on edge k (from corner k to corner k+1).
                let cross = |k: usize| -> (f64, f64) {
                    let (a, b) = (k, (k + 1) % 4);
                    let t = ((level - c[a]) / (c[b] - c[a])).clamp(0.0, 1.0);
                    let (pa, pb) = (corner(a), corner(b));
                    (px(pa.0 + t * (pb.0 - pa.0)), py(pa.1 + t * (pb.1 - pa.1)))
                };
                // Edges whose ends differ, paired; a saddle pairs by the centre's side.
                let edges: Vec<usize> =
                    (0..4).filter(|&k| above[k] != above[(k + 1) % 4]).collect();
                let pairs: Vec<(usize, usize)> = if edges.len() == 4 {
                    let centre_above = c.iter().sum::<f64>() / 4.0 >= level;
                    if centre_above == above[0] {
                        vec![(0, 1), (2, 3)]
                    } else {
                        vec![(3, 0), (1, 2)]
                    }
                } else {
                    vec![(edges[0], edges[1])]
                };
                for (a, b) in pairs {
                    lines.push((cross(a), cross(b)));
                }
            }
        }
    }
    for (width, colour) in [((2.6 * s).max(1.5), WHITE), ((1.2 * s).max(1.0), BLACK)] {
        for &(a, b) in &lines {
            segment(img, a, b, width, colour, clip);
        }
    }
}

/// Antialiased disc of radius r at (cx, cy).
fn disc(img: &mut RgbImage, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
    let (x0, x1) = ((cx - r - 1.0).floor() as i64, (cx + r + 1.0).ceil() as i64);
    let (y0, y1) = ((cy - r - 1.0).floor() as i64, (cy + r + 1.0).ceil() as i64);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
            blend(img, x, y, c, (r + 0.5 - d).clamp(0.0, 1.0) as f32);
        }
    }
}

/// A line of width `w` from a to b (discs stamped along it, max-blended so overlaps stay flat).
pub(crate) fn segment(
    img: &mut RgbImage,
    a: (f64, f64),
    b: (f64, f64),
    w: f64,
    c: [u8; 3],
    clip: [i64; 4],
) {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let n = (len / 0.5).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        if x >= clip[0] as f64 && x < clip[2] as f64 && y >= clip[1] as f64 && y < clip[3] as f64 {
            disc(img, x, y, w / 2.0, c);
        }
    }
}

/// A white figure `width` px wide and 0.75 × width high, its style, and the plot area
/// [x0, y0, x1, y1] inside the margins for tick labels and axis labels.
fn canvas(width: u32) -> Result<(Style, RgbImage, [i64; 4])> {
    if !(200..=20000).contains(&width) {
        return Err(RenderError::BadOption(format!(
            "figure width {width} px must be 200 to 20000"
        )));
    }
    let st = Style::for_width(width);
    let s = st.s;
    let height = (0.75 * width as f32) as i64;
    let img = RgbImage::from_pixel(width, height as u32, Rgb(WHITE));
    let r = [
        (95.0 * s) as i64,
        (25.0 * s) as i64,
        width as i64 - (25.0 * s) as i64,
        height - (70.0 * s) as i64,
    ];
    Ok((st, img, r))
}

/// Draw a 1D plot `width` px wide (height 0.75 × width). Returns the image and the L1 error if an
/// analytic curve was given.
pub fn line_plot(p: &LinePlot, width: u32) -> Result<(RgbImage, Option<f64>)> {
    if p.x.len() != p.y.len() {
        return Err(RenderError::LengthMismatch {
            name: "y",
            got: p.y.len(),
            expected: p.x.len(),
        });
    }
    if p.x.is_empty() {
        return Err(RenderError::BadOption(
            "a line plot needs at least one point".into(),
        ));
    }
    let (st, mut img, r) = canvas(width)?;
    let s = st.s;
    let fin = |v: &&f64| v.is_finite();
    let (xmin, xmax) =
        p.x.iter()
            .filter(fin)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
    let mut ys: Vec<f64> = p.y.iter().copied().filter(|v| v.is_finite()).collect();
    let curve: Vec<(f64, f64)> = match p.exact {
        Some(f) => (0..=1000)
            .map(|k| xmin + (xmax - xmin) * k as f64 / 1000.0)
            .map(|x| (x, f(x)))
            .collect(),
        None => vec![],
    };
    ys.extend(curve.iter().map(|c| c.1).filter(|v| v.is_finite()));
    let (ymin, ymax) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !(xmin.is_finite() && ymin.is_finite()) {
        return Err(RenderError::BadOption("no finite points to plot".into()));
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            0.5 * a.abs().max(1.0)
        };
        [a - d, b + d]
    };
    let (xr, yr) = (pad(xmin, xmax), pad(ymin, ymax));
    let to_px = |x: f64, y: f64| {
        (
            r[0] as f64 + (x - xr[0]) / (xr[1] - xr[0]) * (r[2] - r[0]) as f64,
            r[3] as f64 - (y - yr[0]) / (yr[1] - yr[0]) * (r[3] - r[1]) as f64,
        )
    };
    let blue = [31, 119, 180]; // matplotlib's first colour
    let mut order: Vec<usize> = (0..p.x.len()).collect();
    order.sort_by(|&a, &b| p.x[a].total_cmp(&p.x[b]));
    match p.style {
        Style1D::Points => {
            // Many points of a profile land on the same spot: a disc drawn again within 1/8
            // pixel of one already drawn changes nothing visible, so it is drawn once.
            let mut drawn = std::collections::HashSet::new();
            for &b in &order {
                let (x, y) = to_px(p.x[b], p.y[b]);
                if drawn.insert(((8.0 * x).round() as i64, (8.0 * y).round() as i64)) {
                    disc(&mut img, x, y, 2.5 * s as f64, blue);
                }
            }
        }
        Style1D::Line => {
            for w in order.windows(2) {
                segment(
                    &mut img,
                    to_px(p.x[w[0]], p.y[w[0]]),
                    to_px(p.x[w[1]], p.y[w[1]]),
                    2.0 * s as f64,
                    blue,
                    r,
                );
            }
        }
    }
    for w in curve.windows(2) {
        segment(
            &mut img,
            to_px(w[0].0, w[0].1),
            to_px(w[1].0, w[1].1),
            1.5 * s as f64,
            BLACK,
            r,
        );
    }
    frame(&mut img, r, st.line, BLACK);
    axes(&mut img, &st, r, xr, yr, &p.annotation);
    let l1 = p.exact.map(|f| l1_error(p.x, p.y, f));
    // Legend, top right: the SPH points, the exact curve and its L1 error; and the time.
    let mut ly = r[1] as f32 + 10.0 * s;
    let lx = r[2] as f32 - 10.0 * s;
    let marker = if p.style == Style1D::Points {
        "●"
    } else {
        "━"
    };
    let entries: Vec<(String, [u8; 3])> = std::iter::once((format!("{marker} SPH"), blue))
        .chain(p.exact.map(|_| ("━ exact".to_string(), BLACK)))
        .chain(l1.map(|e| (format!("L1 error = {e:.3e}"), BLACK)))
        .chain(p.annotation.time_text().map(|t| (t, BLACK)))
        .collect();
    for (text, c) in entries {
        draw(
            &mut img,
            &text,
            lx,
            ly,
            st.tick_font,
            c,
            Anchor::At(2, 0),
            false,
        );
        ly += measure(&text, st.tick_font).1 + 4.0 * s;
    }
    Ok((img, l1))
}

/// One series of a [`Chart`]: points joined in the given order, with markers.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// Several series against shared axes, each linear or logarithmic, with a legend: what the
/// benchmark charts (error against wall time, cost against N) are drawn with.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    pub series: Vec<Series>,
    pub log_x: bool,
    pub log_y: bool,
    /// Lines without a marker at each point (long time series).
    pub lines_only: bool,
    pub annotation: Annotation,
}

/// matplotlib's "tab10" colours, one per series in turn.
const TAB10: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// Draws a chart `width` px wide (height 0.75 × width). Points that cannot be shown (non-finite,
/// or ≤ 0 on a log axis) are left out; a chart with none is an error.
pub fn chart(c: &Chart, width: u32) -> Result<RgbImage> {
    let map = |v: f64, log: bool| -> Option<f64> {
        if !v.is_finite() || (log && v <= 0.0) {
            None
        } else if log {
            Some(v.log10())
        } else {
            Some(v)
        }
    };
    let shown: Vec<Vec<(f64, f64)>> = c
        .series
        .iter()
        .map(|s| {
            s.points
                .iter()
                .filter_map(|&(x, y)| Some((map(x, c.log_x)?, map(y, c.log_y)?)))
                .collect()
        })
        .collect();
    let all: Vec<(f64, f64)> = shown.iter().flatten().copied().collect();
    if all.is_empty() {
        return Err(RenderError::BadOption(
            "a chart needs a point to show".into(),
        ));
    }
    let range = |vals: &mut dyn Iterator<Item = f64>, log: bool| -> [f64; 2] {
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let d = if hi > lo {
            0.06 * (hi - lo)
        } else if log {
            0.5
        } else {
            0.5 * lo.abs().max(1.0)
        };
        [lo - d, hi + d]
    };
    let xr = range(&mut all.iter().map(|p| p.0), c.log_x);
    let yr = range(&mut all.iter().map(|p| p.1), c.log_y);
    let (st, mut img, r) = canvas(width)?;
    let s = st.s;
    let to_px = |x: f64, y: f64| {
        (
            r[0] as f64 + (x - xr[0]) / (xr[1] - xr[0]) * (r[2] - r[0]) as f64,
            r[3] as f64 - (y - yr[0]) / (yr[1] - yr[0]) * (r[3] - r[1]) as f64,
        )
    };
    for (k, pts) in shown.iter().enumerate() {
        let colour = TAB10[k % TAB10.len()];
        for w in pts.windows(2) {
            segment(
                &mut img,
                to_px(w[0].0, w[0].1),
                to_px(w[1].0, w[1].1),
                2.0 * s as f64,
                colour,
                r,
            );
        }
        if !c.lines_only {
            for &(x, y) in pts {
                let (px, py) = to_px(x, y);
                disc(&mut img, px, py, 4.0 * s as f64, colour);
            }
        }
    }
    frame(&mut img, r, st.line, BLACK);
    let ticks = |range: [f64; 2], log: bool| {
        if log {
            log_ticks(range)
        } else {
            linear_ticks(range)
        }
    };
    axes_with(
        &mut img,
        &st,
        r,
        &ticks(xr, c.log_x),
        &ticks(yr, c.log_y),
        &c.annotation,
    );
    // Legend: in the corner of the plot area that covers the fewest points, on white.
    let texts: Vec<String> = c.series.iter().map(|x| format!("● {}", x.label)).collect();
    let pad = 8.0 * s;
    let gap = 4.0 * s;
    let w = texts
        .iter()
        .map(|t| measure(t, st.tick_font).0)
        .fold(0.0f32, f32::max)
        + 2.0 * pad;
    let h = texts
        .iter()
        .map(|t| measure(t, st.tick_font).1 + gap)
        .sum::<f32>()
        + 2.0 * pad;
    let points_px: Vec<(f64, f64)> = shown.iter().flatten().map(|&(x, y)| to_px(x, y)).collect();
    let corners = [
        (r[2] as f32 - w - 4.0 * s, r[1] as f32 + 4.0 * s),
        (r[0] as f32 + 4.0 * s, r[1] as f32 + 4.0 * s),
        (r[2] as f32 - w - 4.0 * s, r[3] as f32 - h - 4.0 * s),
        (r[0] as f32 + 4.0 * s, r[3] as f32 - h - 4.0 * s),
    ];
    let covered = |(x0, y0): (f32, f32)| {
        points_px
            .iter()
            .filter(|&&(x, y)| {
                x >= x0 as f64 && x <= (x0 + w) as f64 && y >= y0 as f64 && y <= (y0 + h) as f64
            })
            .count()
    };
    let (bx, by) = corners
        .iter()
        .copied()
        .min_by_key(|&c| covered(c))
        .expect("four corners");
    fill_rect(
        &mut img,
        bx as i64,
        by as i64,
        (bx + w) as i64,
        (by + h) as i64,
        WHITE,
    );
    frame(
        &mut img,
        [bx as i64, by as i64, (bx + w) as i64, (by + h) as i64],
        1,
        [180, 180, 180],
    );
    let mut ly = by + pad;
    for (k, text) in texts.iter().enumerate() {
        draw(
            &mut img,
            text,
            bx + pad,
            ly,
            st.tick_font,
            TAB10[k % TAB10.len()],
            Anchor::At(0, 0),
            false,
        );
        ly += measure(text, st.tick_font).1 + gap;
    }
    Ok(img)
}

#[cfg(test)]
mod chart_tests {
    use super::*;

    #[test]
    fn log_ticks_fall_on_decades() {
        let t = log_ticks([-3.2, 1.1]);
        let labels: Vec<&str> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["10⁻³", "10⁻²", "10⁻¹", "10⁰", "10¹"]);
        // 10⁻³ sits at (−3 + 3.2)/4.3 of the axis.
        assert!((t[0].0 - 0.2 / 4.3).abs() < 1e-12);
    }

    #[test]
    fn a_chart_places_its_points_and_refuses_an_empty_one() {
        let c = Chart {
            series: vec![Series {
                label: "a".into(),
                points: vec![(1.0, 10.0), (100.0, 1000.0), (-1.0, 5.0)],
            }],
            log_x: true,
            log_y: true,
            lines_only: false,
            annotation: Annotation::new("x", "y", ""),
        };
        let img = chart(&c, 800).unwrap();
        assert_eq!((img.width(), img.height()), (800, 600));
        // The two shown points are the corners of the data range, 6% in from the frame: the
        // marker of (1, 10) is drawn in the series colour at the lower left.
        let s = 1.0;
        let r = [95.0 * s, 25.0 * s, 800.0 - 25.0 * s, 600.0 - 70.0 * s];
        let px = r[0] + 0.06 / 1.12 * (r[2] - r[0]);
        let py = r[3] - 0.06 / 1.12 * (r[3] - r[1]);
        assert_eq!(img.get_pixel(px as u32, py as u32).0, TAB10[0]);
        // Beside the point, across the line: inside its marker, outside the line's width.
        let beside = (px as u32 + 2, py as u32 + 2);
        assert_eq!(img.get_pixel(beside.0, beside.1).0, TAB10[0]);
        let bare = chart(
            &Chart {
                lines_only: true,
                ..c.clone()
            },
            800,
        )
        .unwrap();
        assert_eq!(bare.get_pixel(px as u32, py as u32).0, TAB10[0]);
        assert_eq!(bare.get_pixel(beside.0, beside.1).0, WHITE);
        let empty = Chart {
            series: vec![Series {
                label: "none".into(),
                points: vec![(0.0, 1.0)],
            }],
            log_x: true,
            ..Chart::default()
        };
        assert!(chart(&empty, 800).is_err());
    }

    #[test]
    fn markers_land_at_their_coordinates_with_a_ring_at_their_radius() {
        let grid = Grid {
            width: 10,
            height: 10,
            x_range: [-1.0, 1.0],
            y_range: [0.0, 2.0],
            data: vec![0.0; 100],
        };
        let grey = Rgb([100u8, 100, 100]);
        let mut img = RgbImage::from_pixel(800, 800, grey);
        let markers = [
            Marker {
                x: 0.5,
                y: 0.5,
                radius: 0.25,
            },
            // Outside the map: not drawn.
            Marker {
                x: 3.0,
                y: 1.0,
                radius: 0.0,
            },
        ];
        mark(&mut img, [0, 0, 800, 800], &grid, &markers);
        // (0.5, 0.5) is at pixel (600, 600) (y up in data, down in the image).
        assert_eq!(img.get_pixel(600, 600).0, BLACK);
        // The ring: 0.25 in data is 100 px (antialiased: nearly white on the pixel it crosses).
        assert!(img.get_pixel(699, 600).0[0].max(img.get_pixel(700, 600).0[0]) > 230);
        assert!(img.get_pixel(600, 499).0[0].max(img.get_pixel(600, 500).0[0]) > 230);
        // Inside the ring, between dot and ring, the map is untouched.
        assert_eq!(*img.get_pixel(650, 600), grey);
        let untouched = img.pixels().filter(|p| **p == grey).count();
        assert!(untouched > 800 * 800 - 2000, "{untouched}");
    }
}
