//! knuckle's figures: what a figure shows, as data ([`Figure`]: panels of curves, colour
//! maps or filled regions, each axis with its quantity and unit), built by the runs
//! ([`run`]) and the design studies (`crate::study::figure`), and drawn by `plotters`
//! ([`render`]) as SVG or as PNG at print resolution with an embedded font. Keeping the
//! figure as data lets the tests check what it contains (its panels, units, series and
//! peaks) without reading pixels.

pub mod decimate;
pub mod render;
pub mod run;

use std::path::{Path, PathBuf};

use crate::io::atomic::{Pending, WriteError};

/// A colour, as red, green and blue bytes.
pub type Rgb = (u8, u8, u8);

/// The curves' colours, one per series of a panel in turn.
pub const PALETTE: [Rgb; 6] =
    [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14), (23, 190, 207)];

/// A figure: a title block and panels stacked top to bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The first line: what the figure shows.
    pub title: String,
    /// The lines below it: the run's or study's name, the overrides.
    pub subtitle: Vec<String>,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// One panel: a title, its axes and what it draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Above the panel.
    pub title: String,
    /// The horizontal axis: quantity and unit, `time [s]`.
    pub x_label: String,
    /// The vertical axis.
    pub y_label: String,
    /// What is drawn.
    pub content: Content,
    /// Both axes at one scale (a path in a plane, a workspace).
    pub equal_aspect: bool,
    /// Lines of text under the panel (points outside the strokes, what could not be
    /// evaluated).
    pub notes: Vec<String>,
}

/// What a panel draws.
#[derive(Debug, Clone, PartialEq)]
pub enum Content {
    /// Curves or points, and vertical marks (events on a time axis).
    Curves {
        /// The series, in legend order.
        series: Vec<Series>,
        /// Vertical lines at x with a label: stop switch trips, motor failures.
        marks: Vec<Mark>,
    },
    /// Values over a rectangular grid, coloured from the smallest to the largest; NaN
    /// cells (not evaluable) drawn grey.
    ColourMap {
        /// Cell centres' x, ascending.
        x: Vec<f64>,
        /// Cell centres' y, ascending.
        y: Vec<f64>,
        /// `values[j][i]` at `(x[i], y[j])`.
        values: Vec<Vec<f64>>,
        /// The colour bar's quantity and unit.
        value_label: String,
    },
    /// Filled polygons, one colour per class, with a legend of the classes.
    Regions {
        /// The classes: label and colour.
        classes: Vec<(String, Rgb)>,
        /// The polygons: class index and corners.
        cells: Vec<(usize, Vec<(f64, f64)>)>,
    },
}

/// One series of a [`Content::Curves`] panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend's text, with units (`b = 0.1 m`).
    pub label: String,
    /// The points (x, y); non-finite ones are left out of the line.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub style: Style,
    /// Its colour.
    pub colour: Rgb,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A line through the points.
    Line,
    /// A dashed line.
    Dashed,
    /// A line with a marker on every point (discrete study points).
    LineAndMarkers,
    /// Markers only.
    Markers,
    /// Crosses only (points outside the strokes).
    Crosses,
}

/// A vertical mark on a panel's x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// Where \[x axis unit\].
    pub x: f64,
    /// What happened.
    pub label: String,
}

impl Series {
    /// A series of `points` labelled `label` in `style` and `colour`.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style, colour: Rgb) -> Self {
        Series { label: label.into(), points, style, colour }
    }

    /// The span of its finite y values, largest less smallest (0 if none).
    pub fn range(&self) -> f64 {
        let finite = self.points.iter().map(|p| p.1).filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if hi >= lo {
            hi - lo
        } else {
            0.0
        }
    }

    /// The largest magnitude of its finite y values (0 if none).
    pub fn peak(&self) -> f64 {
        self.points.iter().map(|p| p.1.abs()).filter(|v| v.is_finite()).fold(0.0, f64::max)
    }
}

impl Panel {
    /// A panel of curves.
    pub fn curves(title: impl Into<String>, x_label: &str, y_label: &str, series: Vec<Series>) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            content: Content::Curves { series, marks: Vec::new() },
            equal_aspect: false,
            notes: Vec::new(),
        }
    }

    /// The series of a curves panel (none for the other kinds).
    pub fn series(&self) -> &[Series] {
        match &self.content {
            Content::Curves { series, .. } => series,
            _ => &[],
        }
    }
}

/// How much one series may dominate the others of its panel before the panel splits.
pub const DOMINANCE: f64 = 10.0;

/// `panel` split where its series' peaks, or else their ranges, span more than
/// [`DOMINANCE`] times (largest over smallest): the series are sorted so and cut at the
/// largest ratio between
/// neighbours, the larger ones staying and the others moving to a second panel of the
/// same axes, titled so (a split axis: no curve is squashed flat by another), split
/// again if they still span so much. Series that are zero or rounding noise (a peak
/// below 1e-9 of the largest, or below 1e-6 in the panel's unit) stay where they are.
pub fn split_dominated(panel: Panel) -> Vec<Panel> {
    let Content::Curves { series: all, marks } = &panel.content else { return vec![panel] };
    // Crosses mark points of the curves (outside the strokes): they follow their curves.
    let (overlays, series): (Vec<Series>, Vec<Series>) = all.iter().cloned().partition(|s| s.style == Style::Crosses);
    // By peak (a curve far from zero flattens those near it), else by range (a curve
    // that varies much flattens those that vary little).
    let by = |measure: fn(&Series) -> f64| -> Option<(Vec<f64>, Vec<f64>, f64)> {
        let peaks: Vec<f64> = series.iter().map(measure).collect();
        let largest = peaks.iter().copied().fold(0.0, f64::max);
        let mut sorted: Vec<f64> = peaks.iter().copied().filter(|&p| p > 1e-9 * largest && p > 1e-6).collect();
        sorted.sort_by(|a, b| b.total_cmp(a));
        let smallest = *sorted.last()?;
        (largest > DOMINANCE * smallest).then_some((peaks, sorted, largest))
    };
    let Some((peaks, sorted, largest)) = by(Series::peak).or_else(|| by(Series::range)) else { return vec![panel] };
    let counted = |p: f64| p > 1e-9 * largest && p > 1e-6;
    let smallest = *sorted.last().expect("checked above");
    // The cut: below the neighbour of the largest ratio.
    let cut = sorted.windows(2).max_by(|a, b| (a[0] / a[1]).total_cmp(&(b[0] / b[1]))).map_or(smallest, |w| w[1]);
    let (mut big, mut rest) = (Vec::new(), Vec::new());
    for (s, &p) in series.iter().zip(&peaks) {
        if counted(p) && p <= cut {
            rest.push(s.clone())
        } else {
            big.push(s.clone())
        }
    }
    let moved = match rest.as_slice() {
        [one] => one.label.clone(),
        [a, b] => format!("{} and {}", a.label, b.label),
        more => format!("the {} smaller curves", more.len()),
    };
    let (big, rest) = (with_overlays(big, &overlays), with_overlays(rest, &overlays));
    let mut first = panel.clone();
    first.notes.push(format!("split axis: the curves' sizes span more than {DOMINANCE}x; {moved} in the panel below"));
    first.content = Content::Curves { series: big, marks: marks.clone() };
    let mut second = panel.clone();
    second.title = format!("{} (continued: the smaller series)", panel.title);
    second.content = Content::Curves { series: rest, marks: marks.clone() };
    second.notes.clear();
    let mut out = vec![first];
    out.extend(split_dominated(second));
    out
}

/// `curves` followed by the `overlays`, each keeping only its points that lie on one of
/// `curves` (none if it keeps none).
fn with_overlays(curves: Vec<Series>, overlays: &[Series]) -> Vec<Series> {
    let on: std::collections::HashSet<(u64, u64)> =
        curves.iter().flat_map(|c| c.points.iter().map(|p| (p.0.to_bits(), p.1.to_bits()))).collect();
    let kept = overlays.iter().filter_map(|o| {
        let points: Vec<_> =
            o.points.iter().copied().filter(|p| on.contains(&(p.0.to_bits(), p.1.to_bits()))).collect();
        (!points.is_empty()).then(|| Series { points, ..o.clone() })
    });
    let mut out: Vec<Series> = kept.collect();
    out.extend(curves);
    out
}

/// The formats a figure is written in (`--format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Format {
    /// SVG, for the screen and vector editors.
    #[default]
    Svg,
    /// PNG at 300 dpi, 160 mm wide (an A4 page's text column).
    Png,
    /// Both.
    Both,
}

impl Format {
    /// The file extensions this format writes, in order.
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            Format::Svg => &["svg"],
            Format::Png => &["png"],
            Format::Both => &["svg", "png"],
        }
    }

    /// The figure files of `stem` in `dir`: `dir/stem.svg` and/or `dir/stem.png`.
    pub fn paths(self, dir: &Path, stem: &str) -> Vec<PathBuf> {
        self.extensions().iter().map(|e| dir.join(format!("{stem}.{e}"))).collect()
    }
}

/// `figure` rendered into finished temporaries for `paths` (each `.svg` or `.png`),
/// ready to publish with the run's other files.
pub fn figure_files(figure: &Figure, paths: &[PathBuf]) -> Result<Vec<Pending>, WriteError> {
    paths
        .iter()
        .map(|path| {
            let png = path.extension().is_some_and(|e| e == "png");
            let bytes = if png { render::png(figure) } else { render::svg(figure).map(String::into_bytes) };
            let bytes = bytes.map_err(|e| WriteError { path: path.clone(), source: std::io::Error::other(e) })?;
            Pending::with_bytes(path, &bytes)
        })
        .collect()
}
