//! A [`Figure`] drawn by `plotters`: SVG 900 px wide, or PNG 1890 px wide at 300 dpi
//! (160 mm, an A4 page's text column; the `pHYs` chunk says so), the same layout scaled.
//! The PNG's text is set in DejaVu Sans, embedded in knuckle (`core/assets/`, its licence
//! beside it), so a figure looks the same on every machine; the SVG names the font
//! family and leaves the glyphs to the viewer.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use crate::io::figure::{Content, Figure, Panel, Rgb, Series, Style};

/// The SVG's width \[px\]; the PNG is [`PNG_SCALE`] times as large.
pub const SVG_WIDTH: u32 = 900;
/// The PNG's scale over the SVG: 1890 px, 160 mm at 300 dpi.
pub const PNG_SCALE: f64 = 2.1;
/// The PNG's resolution \[dots per inch\].
pub const PNG_DPI: f64 = 300.0;

const FONT: &str = "sans-serif";
const TITLE_LINE: f64 = 18.0;
const PANEL_HEIGHT: f64 = 250.0;
const NOTE_LINE: f64 = 14.0;
const LEFT: f64 = 10.0;
const LEGEND: f64 = 190.0;
const Y_LABELS: f64 = 70.0;
const X_LABELS: f64 = 42.0;
const PANEL_TITLE: f64 = 22.0;
/// The colour levels of a colour map (and its bar).
const COLOUR_LEVELS: usize = 20;

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("the figure could not be drawn: {0}")]
pub struct RenderError(String);

fn failed(e: impl std::fmt::Display) -> RenderError {
    RenderError(e.to_string())
}

/// The embedded font, registered with plotters once.
fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
        if plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_err() {
            unreachable!("DejaVuSans.ttf is a valid font");
        }
    });
}

/// The height of `figure` at scale 1 \[px\].
fn height(figure: &Figure) -> f64 {
    let title = TITLE_LINE * (1.5 + figure.subtitle.len() as f64) + 8.0;
    title + figure.panels.iter().map(|p| PANEL_HEIGHT + NOTE_LINE * p.notes.len() as f64).sum::<f64>()
}

/// `figure` as an SVG document.
pub fn svg(figure: &Figure) -> Result<String, RenderError> {
    register_font();
    let size = (SVG_WIDTH, height(figure).ceil() as u32);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw(&root, figure, 1.0)?;
        root.present().map_err(failed)?;
    }
    Ok(out)
}

/// `figure` as a PNG file's bytes, at [`PNG_DPI`].
pub fn png(figure: &Figure) -> Result<Vec<u8>, RenderError> {
    register_font();
    let (w, h) = ((SVG_WIDTH as f64 * PNG_SCALE).round() as u32, (height(figure) * PNG_SCALE).ceil() as u32);
    let mut pixels = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw(&root, figure, PNG_SCALE)?;
        root.present().map_err(failed)?;
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    let per_metre = (PNG_DPI / 0.0254).round() as u32;
    encoder.set_pixel_dims(Some(png::PixelDimensions { xppu: per_metre, yppu: per_metre, unit: png::Unit::Meter }));
    let mut writer = encoder.write_header().map_err(failed)?;
    writer.write_image_data(&pixels).map_err(failed)?;
    writer.finish().map_err(failed)?;
    Ok(bytes)
}

fn colour((r, g, b): Rgb) -> RGBColor {
    RGBColor(r, g, b)
}

/// The figure into `root` at scale `s`.
fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure, s: f64) -> Result<(), RenderError> {
    let px = |v: f64| (v * s).round() as i32;
    root.fill(&WHITE).map_err(failed)?;
    let title_font = (FONT, 15.0 * s).into_font();
    let font = (FONT, 12.0 * s).into_font();
    root.draw(&Text::new(figure.title.clone(), (px(LEFT), px(8.0)), title_font)).map_err(failed)?;
    for (i, line) in figure.subtitle.iter().enumerate() {
        let y = px(8.0 + TITLE_LINE * (1.2 + i as f64));
        root.draw(&Text::new(line.clone(), (px(LEFT), y), font.clone().color(&RGBColor(80, 80, 80))))
            .map_err(failed)?;
    }
    let mut top = TITLE_LINE * (1.5 + figure.subtitle.len() as f64) + 8.0;
    let (width, _) = root.dim_in_pixel();
    for panel in &figure.panels {
        let h = PANEL_HEIGHT + NOTE_LINE * panel.notes.len() as f64;
        let area = root.clone().shrink((0, px(top)), (width, px(h) as u32));
        draw_panel(&area, panel, s)?;
        top += h;
    }
    Ok(())
}

/// The pixel size of a panel's plot at scale `s` in an area `width` wide.
pub fn plot_pixels(width: u32, s: f64) -> (f64, f64) {
    let w = width as f64 - (LEFT + LEGEND + Y_LABELS) * s;
    let h = (PANEL_HEIGHT - PANEL_TITLE - X_LABELS - 8.0) * s;
    (w, h)
}

/// The finite bounds of `points`, widened where empty or flat, padded 5 %.
fn bounds(points: impl Iterator<Item = (f64, f64)>) -> ([f64; 2], [f64; 2]) {
    let (mut x, mut y) = ([f64::INFINITY, f64::NEG_INFINITY], [f64::INFINITY, f64::NEG_INFINITY]);
    for (a, b) in points.filter(|(a, b)| a.is_finite() && b.is_finite()) {
        x = [x[0].min(a), x[1].max(a)];
        y = [y[0].min(b), y[1].max(b)];
    }
    let fix = |r: [f64; 2], pad: bool| {
        if !r[0].is_finite() {
            return [0.0, 1.0];
        }
        if r[1] - r[0] <= 1e-12 * (1.0 + r[1].abs()) {
            return [r[0] - 0.5 - 0.05 * r[0].abs(), r[1] + 0.5 + 0.05 * r[1].abs()];
        }
        // A variation below a millionth of the values is drawn flat (rounding noise, not
        // an axis of ten-digit ticks).
        let least = 1e-6 * r[0].abs().max(r[1].abs());
        if r[1] - r[0] < least {
            let c = (r[0] + r[1]) / 2.0;
            return [c - least / 2.0, c + least / 2.0];
        }
        let p = if pad { 0.05 * (r[1] - r[0]) } else { 0.0 };
        [r[0] - p, r[1] + p]
    };
    (fix(x, false), fix(y, true))
}

/// `x` and `y` widened about their centres so that a unit is as long on both axes in a
/// plot of `pixels`.
pub fn equal_aspect(x: [f64; 2], y: [f64; 2], (w, h): (f64, f64)) -> ([f64; 2], [f64; 2]) {
    let (sx, sy) = ((x[1] - x[0]) / w, (y[1] - y[0]) / h);
    let scale = sx.max(sy);
    let widen = |r: [f64; 2], pixels: f64| {
        let (c, half) = ((r[0] + r[1]) / 2.0, scale * pixels / 2.0);
        [c - half, c + half]
    };
    (widen(x, w), widen(y, h))
}

/// The ranges a panel is drawn over (what the tests check the aspect of).
pub fn panel_ranges(panel: &Panel, s: f64) -> ([f64; 2], [f64; 2]) {
    let (x, y) = match &panel.content {
        Content::Curves { series, .. } => bounds(series.iter().flat_map(|c| c.points.iter().copied())),
        Content::ColourMap { x, y, .. } => {
            let half = |v: &[f64]| if v.len() > 1 { (v[1] - v[0]) / 2.0 } else { 0.5 };
            let (hx, hy) = (half(x), half(y));
            let ends =
                |v: &[f64], h: f64| [v.first().copied().unwrap_or(0.0) - h, v.last().copied().unwrap_or(1.0) + h];
            (ends(x, hx), ends(y, hy))
        }
        Content::Regions { cells, .. } => bounds(cells.iter().flat_map(|(_, c)| c.iter().copied())),
    };
    if panel.equal_aspect {
        equal_aspect(x, y, plot_pixels((SVG_WIDTH as f64 * s) as u32, s))
    } else {
        (x, y)
    }
}

/// A tick's text on an axis spanning `span`: as many decimals as the ticks' spacing
/// needs (about a sixth of the span), and never `-0`.
pub fn tick_label(v: f64, span: f64) -> String {
    let step = span / 6.0;
    let decimals = if step > 0.0 && step.is_finite() { (-step.log10().floor()).max(0.0) as usize + 1 } else { 1 };
    let text = format!("{v:.decimals$}");
    let text = if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.').to_string() } else { text };
    if text == "-0" {
        "0".into()
    } else {
        text
    }
}

/// The colour of `u` in [0, 1] on a perceptually ordered scale (viridis's anchors).
pub fn scale_colour(u: f64) -> Rgb {
    const ANCHORS: [Rgb; 5] = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];
    let u = u.clamp(0.0, 1.0) * (ANCHORS.len() - 1) as f64;
    let (i, f) = ((u.floor() as usize).min(ANCHORS.len() - 2), u - u.floor().min((ANCHORS.len() - 2) as f64));
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// One panel into `area` at scale `s`: title, plot with its axes, legend at the right,
/// notes under it.
fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel, s: f64) -> Result<(), RenderError> {
    let px = |v: f64| (v * s).round() as i32;
    let font = (FONT, 12.0 * s).into_font();
    area.draw(&Text::new(panel.title.clone(), (px(LEFT + Y_LABELS), px(4.0)), (FONT, 13.0 * s).into_font()))
        .map_err(failed)?;
    let (width, _) = area.dim_in_pixel();
    let plot_height = PANEL_HEIGHT - 8.0;
    let plot_area = area.clone().shrink(
        (px(LEFT), px(PANEL_TITLE)),
        ((width as f64 - (LEFT + LEGEND) * s) as u32, px(plot_height - PANEL_TITLE) as u32),
    );
    let (x, y) = panel_ranges(panel, s);
    let mut chart = ChartBuilder::on(&plot_area)
        .x_label_area_size(px(X_LABELS))
        .y_label_area_size(px(Y_LABELS))
        .build_cartesian_2d(x[0]..x[1], y[0]..y[1])
        .map_err(failed)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.clone())
        .y_desc(panel.y_label.clone())
        .label_style(font.clone())
        .axis_desc_style(font.clone())
        .x_labels(8)
        .y_labels(6)
        .x_label_formatter(&|v| tick_label(*v, x[1] - x[0]))
        .y_label_formatter(&|v| tick_label(*v, y[1] - y[0]))
        .max_light_lines(1)
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(RGBColor(245, 245, 245))
        .draw()
        .map_err(failed)?;
    let legend_x = px(width as f64 / s - LEGEND + 6.0);
    let mut legend: Vec<(String, Rgb, Style)> = Vec::new();
    match &panel.content {
        Content::Curves { series, marks } => {
            for c in series {
                draw_series(&mut chart, c, s)?;
                legend.push((c.label.clone(), c.colour, c.style));
            }
            for (i, m) in marks.iter().enumerate() {
                let grey = RGBColor(120, 120, 120);
                chart.draw_series(LineSeries::new([(m.x, y[0]), (m.x, y[1])], grey.stroke_width(1))).map_err(failed)?;
                let at = y[1] - (y[1] - y[0]) * (0.02 + 0.08 * (i % 4) as f64);
                // Right of the line in the plot's left half, left of it in the right half.
                let side = if m.x > (x[0] + x[1]) / 2.0 { HPos::Right } else { HPos::Left };
                let style = (FONT, 10.0 * s).into_font().color(&grey).pos(Pos::new(side, VPos::Top));
                let label = Text::new(format!(" {} ", m.label), (m.x, at), style);
                chart.draw_series(std::iter::once(label)).map_err(failed)?;
            }
        }
        Content::ColourMap { x: xs, y: ys, values, value_label } => {
            let (cells, lo, hi) = colour_cells(xs, ys, values);
            chart.draw_series(cells).map_err(failed)?;
            draw_colour_bar(area, [legend_x, px(PANEL_TITLE + 4.0)], [lo, hi], value_label, s)?;
        }
        Content::Regions { classes, cells } => {
            let polygons = cells.iter().map(|(k, c)| Polygon::new(c.clone(), colour(classes[*k].1).filled()));
            chart.draw_series(polygons).map_err(failed)?;
            legend.extend(classes.iter().map(|(l, c)| (l.clone(), *c, Style::Markers)));
        }
    }
    draw_legend(area, &legend, legend_x, s)?;
    for (i, note) in panel.notes.iter().enumerate() {
        let y0 = px(PANEL_HEIGHT - 4.0 + NOTE_LINE * i as f64);
        area.draw(&Text::new(note.clone(), (px(LEFT + Y_LABELS), y0), (FONT, 11.0 * s).into_font())).map_err(failed)?;
    }
    Ok(())
}

/// The legend at `x` of `area`: a swatch (a line, or a square for markers) and the label
/// of each entry, the first 14 and a count of the rest.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    legend: &[(String, Rgb, Style)],
    legend_x: i32,
    s: f64,
) -> Result<(), RenderError> {
    let px = |v: f64| (v * s).round() as i32;
    for (i, (label, c, style)) in legend.iter().take(14).enumerate() {
        let y0 = px(PANEL_TITLE + 12.0 + 15.0 * i as f64);
        let c = colour(*c);
        match style {
            Style::Markers | Style::Crosses => {
                let square = [(legend_x, y0 - px(5.0)), (legend_x + px(10.0), y0 + px(5.0))];
                area.draw(&Rectangle::new(square, c.filled())).map_err(failed)?;
            }
            _ => {
                let stroke = c.stroke_width(px(2.0) as u32);
                area.draw(&PathElement::new(vec![(legend_x, y0), (legend_x + px(18.0), y0)], stroke))
                    .map_err(failed)?;
            }
        }
        let text = Text::new(label.clone(), (legend_x + px(24.0), y0 - px(6.0)), (FONT, 11.0 * s).into_font());
        area.draw(&text).map_err(failed)?;
    }
    if legend.len() > 14 {
        let y0 = px(PANEL_TITLE + 12.0 + 15.0 * 14.0);
        let more = format!("... and {} more", legend.len() - 14);
        area.draw(&Text::new(more, (legend_x, y0 - px(6.0)), (FONT, 11.0 * s).into_font())).map_err(failed)?;
    }
    Ok(())
}

/// A colour map's cells: each row's runs of one colour level as one rectangle (the SVG
/// stays small), grey where a value is not finite; and the values' range.
fn colour_cells(xs: &[f64], ys: &[f64], values: &[Vec<f64>]) -> (Vec<Rectangle<(f64, f64)>>, f64, f64) {
    let finite = values.iter().flatten().copied().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let span = if hi > lo { hi - lo } else { 1.0 };
    let half = |v: &[f64]| if v.len() > 1 { (v[1] - v[0]) / 2.0 } else { 0.5 };
    let (hx, hy) = (half(xs), half(ys));
    // Each row's runs of one colour level as one rectangle (the SVG stays small).
    let level = |v: f64| {
        if v.is_finite() {
            ((v - lo) / span * COLOUR_LEVELS as f64).floor().min(COLOUR_LEVELS as f64 - 1.0) as i32
        } else {
            -1
        }
    };
    let mut cells = Vec::new();
    for (&cy, row) in ys.iter().zip(values) {
        let mut i = 0;
        while i < row.len().min(xs.len()) {
            let k = level(row[i]);
            let mut end = i + 1;
            while end < row.len().min(xs.len()) && level(row[end]) == k {
                end += 1;
            }
            let c = if k < 0 {
                RGBColor(200, 200, 200)
            } else {
                colour(scale_colour((k as f64 + 0.5) / COLOUR_LEVELS as f64))
            };
            cells.push(Rectangle::new([(xs[i] - hx, cy - hy), (xs[end - 1] + hx, cy + hy)], c.filled()));
            i = end;
        }
    }
    (cells, lo, hi)
}

/// One series into `chart`: its finite runs as lines (dashed or not), or its points as
/// markers or crosses.
fn draw_series<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    series: &Series,
    s: f64,
) -> Result<(), RenderError> {
    let c = colour(series.colour);
    let line = c.stroke_width((1.4 * s).round().max(1.0) as u32);
    let runs = series.points.split(|(a, b)| !(a.is_finite() && b.is_finite())).filter(|r| !r.is_empty());
    let r = (3.0 * s).round() as i32;
    match series.style {
        Style::Line | Style::LineAndMarkers => {
            for run in runs {
                chart.draw_series(LineSeries::new(run.iter().copied(), line)).map_err(failed)?;
            }
        }
        Style::Dashed => {
            for run in runs {
                let dashed = DashedLineSeries::new(run.iter().copied(), (6.0 * s) as i32, (4.0 * s) as i32, line);
                chart.draw_series(dashed).map_err(failed)?;
            }
        }
        Style::Markers | Style::Crosses => {}
    }
    let finite = series.points.iter().copied().filter(|(a, b)| a.is_finite() && b.is_finite());
    match series.style {
        Style::LineAndMarkers | Style::Markers => {
            chart.draw_series(finite.map(|p| Circle::new(p, r, c.filled()))).map_err(failed)?;
        }
        Style::Crosses => {
            let r = (2.0 * s).round() as i32;
            chart.draw_series(finite.map(|p| Cross::new(p, r, c.stroke_width(1)))).map_err(failed)?;
        }
        Style::Line | Style::Dashed => {}
    }
    Ok(())
}

/// A vertical colour bar at `[x, y]` of the range `[lo, hi]`, labelled.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    [x, y]: [i32; 2],
    [lo, hi]: [f64; 2],
    label: &str,
    s: f64,
) -> Result<(), RenderError> {
    let px = |v: f64| (v * s).round() as i32;
    let (steps, height) = (40, px(150.0));
    for k in 0..steps {
        let u = 1.0 - (k as f64 + 0.5) / steps as f64;
        let (y0, y1) = (y + height * k / steps, y + height * (k + 1) / steps);
        area.draw(&Rectangle::new([(x, y0), (x + px(16.0), y1)], colour(scale_colour(u)).filled())).map_err(failed)?;
    }
    let font = (FONT, 11.0 * s).into_font();
    let number = |v: f64| crate::naming::number((v * 1e3).round() / 1e3);
    area.draw(&Text::new(number(hi), (x + px(22.0), y), font.clone())).map_err(failed)?;
    area.draw(&Text::new(number(lo), (x + px(22.0), y + height - px(10.0)), font.clone())).map_err(failed)?;
    area.draw(&Text::new(label.to_string(), (x, y + height + px(8.0)), font)).map_err(failed)?;
    Ok(())
}
