//! Drawing for the figures (`beatnote-tools figures`) and the bench plot (`beatnote
//! bench`): colour-mapped tiles, composites with titles and colour bars, and line and
//! marker plots (plotters, bitmap backend, text through ab_glyph).
//!
//! plotters needs a TrueType font for its text; [`ensure_font`] registers the first of
//! `$BEATNOTE_FONT` and the usual DejaVu Sans locations (Debian/Ubuntu:
//! `fonts-dejavu-core`, which tools/setup.sh installs).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Context, Result, bail};
use beatnote_output::{diverging, turbo, write_atomic};
use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::ranged1d::{BoldPoints, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};
use plotters_backend::{BackendCoord, DrawingErrorKind};

// What callers need to fill in a [`Series`] and [`Axes`], so that they need no plotters
// dependency of their own.
pub use plotters::chart::SeriesLabelPosition;
pub use plotters::style::RGBColor;

/// Font family name the figures use.
pub const FONT: &str = "sans-serif";

/// Where a sans-serif TrueType font is looked for (after `$BEATNOTE_FONT`).
pub const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/local/share/fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
];

/// Registers the plot font once per process; the error says how to get one.
pub fn ensure_font() -> Result<PathBuf> {
    static FONT_PATH: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    FONT_PATH
        .get_or_init(|| {
            let env = std::env::var_os("BEATNOTE_FONT").map(PathBuf::from);
            let path = env
                .clone()
                .into_iter()
                .chain(FONT_CANDIDATES.iter().map(PathBuf::from))
                .find(|p| p.is_file())
                .ok_or_else(|| {
                    format!(
                        "the figures' text needs a TrueType font and none was found{}; \
                         install one (`apt-get install fonts-dejavu-core`, as tools/setup.sh does) \
                         or point BEATNOTE_FONT at a .ttf file",
                        env.map(|p| format!(" (BEATNOTE_FONT={} does not exist)", p.display()))
                            .unwrap_or_default()
                    )
                })?;
            let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            // plotters keeps fonts for the life of the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            register_font(FONT, FontStyle::Normal, bytes)
                .map_err(|_| format!("{}: not a usable TrueType font", path.display()))?;
            Ok(path)
        })
        .clone()
        .map_err(anyhow::Error::msg)
}

/// How values become colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColourMap {
    /// Turbo from `lo` (blue) to `hi` (red).
    Turbo,
    /// Blue – grey – red, symmetric about the middle of the range.
    Diverging,
}

impl ColourMap {
    /// Colours a tile is quantised to (colour bars are continuous).
    pub fn levels(self) -> usize {
        match self {
            ColourMap::Turbo => 64,
            ColourMap::Diverging => 21,
        }
    }

    /// Colour of `t` ∈ [0, 1] along the map.
    pub fn at(self, t: f64) -> [u8; 3] {
        match self {
            ColourMap::Turbo => turbo(t as f32),
            ColourMap::Diverging => diverging((2.0 * t - 1.0) as f32),
        }
    }
}

/// Grey of pixels without a value.
pub const INVALID_RGB: [u8; 3] = [96, 96, 96];

/// An RGB image.
#[derive(Debug, Clone)]
pub struct Raster {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Raster {
    /// Colour-maps `values` (row-major) over `[lo, hi]`; `None` entries are grey.
    pub fn map(
        width: usize,
        height: usize,
        values: &[Option<f64>],
        lo: f64,
        hi: f64,
        map: ColourMap,
    ) -> Self {
        let mut rgb = Vec::with_capacity(width * height * 3);
        for v in values {
            rgb.extend_from_slice(&match v {
                Some(v) if v.is_finite() => {
                    // Quantised: the noise of the maps is what makes their PNGs large,
                    // and the steps are finer than the eye tells apart.
                    let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
                    let levels = map.levels();
                    let q = ((t * levels as f64).floor() as usize).min(levels - 1);
                    map.at((q as f64 + 0.5) / levels as f64)
                }
                _ => INVALID_RGB,
            });
        }
        Self { width, height, rgb }
    }

    /// Nearest-neighbour enlargement by an integer factor.
    pub fn scaled(&self, k: usize) -> Self {
        if k <= 1 {
            return self.clone();
        }
        let (w, h) = (self.width * k, self.height * k);
        let mut rgb = vec![0u8; w * h * 3];
        for y in 0..h {
            for x in 0..w {
                let s = ((y / k) * self.width + x / k) * 3;
                let d = (y * w + x) * 3;
                rgb[d..d + 3].copy_from_slice(&self.rgb[s..s + 3]);
            }
        }
        Self {
            width: w,
            height: h,
            rgb,
        }
    }
}

/// One image of a composite, with its title (one or two lines).
pub struct Tile {
    pub image: Raster,
    pub title: String,
}

/// A colour bar under a row of tiles.
pub struct ColourBar {
    pub lo: f64,
    pub hi: f64,
    pub map: ColourMap,
    /// Tick labels are `value × scale` with `decimals` decimals, then `label`.
    pub scale: f64,
    pub decimals: usize,
    pub label: String,
}

/// A row of tiles sharing one colour bar.
pub struct Row {
    pub tiles: Vec<Tile>,
    pub bar: Option<ColourBar>,
}

/// A text to draw: content, top-left (or anchor) position, size, horizontal anchor.
type Label = (String, (i32, i32), u32, Option<HPos>);

const MARGIN: usize = 12;
const GAP: usize = 12;
const TITLE_PX: u32 = 15;
const TITLE_LINE: usize = 19;
const BAR_H: usize = 12;
const BAR_BLOCK: usize = 12 + BAR_H + 4 + 16 + 8;
const HEADING_H: usize = 28;

/// Height of a row's titles: its tallest title's lines.
fn row_title_h(r: &Row) -> usize {
    r.tiles
        .iter()
        .map(|t| t.title.lines().count().max(1))
        .max()
        .unwrap_or(1)
        * TITLE_LINE
}

/// Width of a row's tiles and the gaps between them.
fn row_w(r: &Row) -> usize {
    r.tiles.iter().map(|t| t.image.width).sum::<usize>() + GAP * r.tiles.len().saturating_sub(1)
}

/// Height of a row's tallest tile.
fn row_image_h(r: &Row) -> usize {
    r.tiles.iter().map(|t| t.image.height).max().unwrap_or(0)
}

/// Height of a row: titles, tiles and its colour bar.
fn row_h(r: &Row) -> usize {
    row_title_h(r) + row_image_h(r) + if r.bar.is_some() { BAR_BLOCK } else { 0 }
}

/// Lays rows of tiles out on a white page: a heading, each tile under its title, a
/// colour bar under each row, and writes the PNG (atomically).
pub fn composite(path: &Path, heading: &str, rows: &[Row], footer: &str) -> Result<()> {
    ensure_font()?;
    let footer_h = if footer.is_empty() {
        0
    } else {
        footer.lines().count() * 16 + 6
    };
    let width = 2 * MARGIN + rows.iter().map(row_w).max().unwrap_or(0).max(360);
    let height =
        2 * MARGIN + HEADING_H + rows.iter().map(|r| row_h(r) + GAP).sum::<usize>() + footer_h;
    let mut buf = vec![255u8; width * height * 3];

    // Raster content first (tiles, colour ramps), text after, on top.
    let mut texts: Vec<Label> = Vec::new();
    texts.push((
        heading.to_string(),
        (MARGIN as i32, MARGIN as i32),
        18,
        None,
    ));
    let mut y = MARGIN + HEADING_H;
    for row in rows {
        y = draw_row(&mut buf, width, row, y, &mut texts) + GAP;
    }
    for (i, line) in footer.lines().enumerate() {
        texts.push((
            line.to_string(),
            (MARGIN as i32, (y + i * 16) as i32),
            12,
            None,
        ));
    }
    draw_texts(&mut buf, (width, height), &texts, path)?;
    save_png(path, width, height, &buf)
}

/// Blits a row's tiles at `y` and its colour bar under them into `buf` (`width` pixels
/// wide), queues their text; returns the y under the row.
fn draw_row(buf: &mut [u8], width: usize, row: &Row, y: usize, texts: &mut Vec<Label>) -> usize {
    let title_h = row_title_h(row);
    let mut x = MARGIN;
    for tile in &row.tiles {
        for (i, line) in tile.title.lines().enumerate() {
            texts.push((
                line.to_string(),
                (x as i32, (y + i * TITLE_LINE) as i32),
                TITLE_PX,
                None,
            ));
        }
        blit(buf, width, &tile.image, x, y + title_h);
        x += tile.image.width + GAP;
    }
    let mut ry = y + title_h + row_image_h(row);
    if let Some(bar) = &row.bar {
        draw_colour_bar(buf, width, bar, ry + 12, row_w(row).max(200), texts);
        ry += BAR_BLOCK;
    }
    ry
}

/// A colour bar `bar_w` pixels wide at `bar_y`: the ramp, five ticks with their values
/// and the label (the text queued in `texts`).
fn draw_colour_bar(
    buf: &mut [u8],
    width: usize,
    bar: &ColourBar,
    bar_y: usize,
    bar_w: usize,
    texts: &mut Vec<Label>,
) {
    let bar_x = MARGIN;
    for i in 0..bar_w {
        let c = bar.map.at(i as f64 / (bar_w - 1) as f64);
        for yy in bar_y..bar_y + BAR_H {
            let p = (yy * width + bar_x + i) * 3;
            buf[p..p + 3].copy_from_slice(&c);
        }
    }
    let ticks = 5;
    for k in 0..ticks {
        let t = k as f64 / (ticks - 1) as f64;
        let tx = bar_x + ((bar_w - 1) as f64 * t).round() as usize;
        for yy in bar_y + BAR_H..bar_y + BAR_H + 4 {
            let p = (yy * width + tx) * 3;
            buf[p..p + 3].copy_from_slice(&[0, 0, 0]);
        }
        let v = (bar.lo + (bar.hi - bar.lo) * t) * bar.scale;
        let mut s = format!("{v:.prec$}", prec = bar.decimals);
        if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
            s.remove(0);
        }
        let pos = match k {
            0 => HPos::Left,
            k if k == ticks - 1 => HPos::Right,
            _ => HPos::Center,
        };
        texts.push((s, (tx as i32, (bar_y + BAR_H + 5) as i32), 13, Some(pos)));
    }
    texts.push((
        bar.label.clone(),
        ((bar_x + bar_w / 2) as i32, (bar_y + BAR_H + 20) as i32),
        13,
        Some(HPos::Center),
    ));
}

/// Draws `texts` in black onto the RGB page `buf` of `size` pixels (to be `path`).
fn draw_texts(buf: &mut [u8], size: (usize, usize), texts: &[Label], path: &Path) -> Result<()> {
    let root = BitMapBackend::with_buffer(buf, (size.0 as u32, size.1 as u32)).into_drawing_area();
    for (s, pos, px, h) in texts {
        let style = TextStyle::from((FONT, *px).into_font()).color(&BLACK);
        let style = match h {
            Some(h) => style.pos(Pos::new(*h, VPos::Top)),
            None => style,
        };
        root.draw(&Text::new(s.as_str(), *pos, style))
            .map_err(|e| anyhow::anyhow!("drawing text: {e}"))?;
    }
    root.present()
        .map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
    Ok(())
}

fn blit(buf: &mut [u8], width: usize, img: &Raster, x0: usize, y0: usize) {
    for y in 0..img.height {
        let d = ((y0 + y) * width + x0) * 3;
        let s = y * img.width * 3;
        buf[d..d + img.width * 3].copy_from_slice(&img.rgb[s..s + img.width * 3]);
    }
}

/// The shape drawn at each point of a [`Series`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// A filled disc.
    Circle,
    /// A filled square.
    Square,
    /// A filled triangle, apex up.
    Triangle,
    /// A filled diamond.
    Diamond,
    /// A diagonal cross (×).
    Cross,
    /// An unfilled circle, twice the size of the others: rings points drawn by another
    /// series (e.g. the runs on a Pareto front).
    Ring,
}

impl Marker {
    /// The filled shapes, for telling series apart.
    pub const SHAPES: [Marker; 5] = [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
        Marker::Cross,
    ];
}

/// The marker `marker`, `r` pixels in radius, centred on the point `at` (in any
/// coordinates): a plotters element, drawn straight onto the backend.
struct MarkerAt<C> {
    marker: Marker,
    at: C,
    r: i32,
    style: ShapeStyle,
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a MarkerAt<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for MarkerAt<C> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut pos: I,
        backend: &mut DB,
        _parent_dim: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = pos.next() else {
            return Ok(());
        };
        let (r, s) = (self.r, &self.style);
        let k = r + 1;
        match self.marker {
            Marker::Circle => backend.draw_circle((x, y), r as u32, s, true),
            Marker::Ring => backend.draw_circle((x, y), 2 * r as u32, s, false),
            Marker::Square => backend.draw_rect((x - r, y - r), (x + r, y + r), s, true),
            Marker::Triangle => {
                backend.fill_polygon([(x, y - k), (x + k, y + k - 1), (x - k, y + k - 1)], s)
            }
            Marker::Diamond => {
                backend.fill_polygon([(x, y - k), (x + k, y), (x, y + k), (x - k, y)], s)
            }
            Marker::Cross => {
                backend.draw_line((x - r, y - r), (x + r, y + r), s)?;
                backend.draw_line((x - r, y + r), (x + r, y - r), s)
            }
        }
    }
}

/// A line (optionally with markers) of a plot.
pub struct Series {
    pub label: String,
    pub colour: RGBColor,
    pub points: Vec<(f64, f64)>,
    /// Draw a line through the points (in order); otherwise markers only.
    pub line: bool,
    /// The shape at each point; `None`: the line alone.
    pub marker: Option<Marker>,
    /// Text next to each point (same order as `points`); empty: none.
    pub point_labels: Vec<String>,
    /// Thin and light: context (e.g. individual samples behind a median).
    pub faint: bool,
}

/// Axes of a plot.
pub struct Axes {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub x_log: bool,
    pub y_log: bool,
    pub legend: Legend,
    /// How the tick labels read; with [`Ticks::Si`] the axis label names no unit.
    pub x_ticks: Ticks,
    pub y_ticks: Ticks,
}

/// How an axis's tick labels read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ticks {
    /// Numbers with as few digits as they need (1000, 0.5, 0.01); the axis label says
    /// the unit.
    Plain,
    /// Engineering units: the value × `per_value` in `unit`, with an SI prefix and as
    /// few digits as it needs. Hz: `10 MHz`, `1 GHz`; values in mm with unit `m` and
    /// `per_value` 1e-3: `10 µm`, `1 mm`, `1 m`.
    Si { unit: &'static str, per_value: f64 },
}

impl Ticks {
    /// Engineering units for values in `unit`.
    pub const fn si(unit: &'static str) -> Self {
        Ticks::Si {
            unit,
            per_value: 1.0,
        }
    }

    /// The label of the tick at `v`.
    pub fn label(self, v: f64) -> String {
        match self {
            Ticks::Plain => tick(v),
            Ticks::Si { unit, per_value } => si(v * per_value, unit),
        }
    }
}

/// Where the labelled series are named.
#[derive(Debug, Clone)]
pub enum Legend {
    /// In a box over the plotting area.
    Inside(SeriesLabelPosition),
    /// In a column this many pixels wide right of the plot, clear of the data.
    Right(u32),
}

/// The stroke of a series: full colour 2 px, or faint 1 px.
fn series_style(s: &Series) -> ShapeStyle {
    let colour = if s.faint {
        s.colour.mix(0.35)
    } else {
        s.colour.to_rgba()
    };
    ShapeStyle::from(colour).stroke_width(if s.faint { 1 } else { 2 })
}

/// A tick label: as few digits as the value needs (1000, 0.5, 0.01).
fn tick(v: f64) -> String {
    // Linear axes step through zero in floating point (2.2e-16).
    if v.abs() < 1e-9 {
        return "0".into();
    }
    for d in 0..6 {
        let s = format!("{v:.d$}");
        if (s.parse::<f64>().unwrap_or(f64::NAN) - v).abs() <= 1e-9 * v.abs().max(1e-12) {
            return s;
        }
    }
    format!("{v:.3e}")
}

/// `v` (in `unit`) with the SI prefix that leaves 1 to 999 before it: `10 MHz`, `1 µm`.
fn si(v: f64, unit: &str) -> String {
    const PREFIXES: [&str; 9] = ["p", "n", "µ", "m", "", "k", "M", "G", "T"];
    if v == 0.0 || !v.is_finite() {
        return format!("{} {unit}", tick(v));
    }
    // Thousands above pico; the nudge keeps exact powers (1e-3) out of the decade below.
    let k = ((v.abs().log10() + 1e-9) / 3.0).floor().clamp(-4.0, 4.0) as i32;
    // Scaled up by a multiplication for negative k, as in `log_ticks`: 1e-6 · 1e6 is 1.
    let mantissa = if k < 0 {
        v * 1e3f64.powi(-k)
    } else {
        v / 1e3f64.powi(k)
    };
    format!("{} {}{unit}", tick(mantissa), PREFIXES[(k + 4) as usize])
}

/// Tick marks of a log axis over `[lo, hi]`: (labelled, grid lines). Labels at the
/// powers of ten over two decades and more, at 1, 2 and 5 × 10ⁿ over one or two, at
/// every n × 10ⁿ below that (plotters labels only powers of ten, which leaves an axis
/// inside one decade bare); grid lines at every n × 10ⁿ.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let decades = (hi / lo).log10();
    let labelled: &[u32] = if decades >= 2.0 {
        &[1]
    } else if decades >= 0.8 {
        &[1, 2, 5]
    } else {
        &[1, 2, 3, 4, 5, 6, 7, 8, 9]
    };
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let (mut bold, mut light) = (Vec::new(), Vec::new());
    for d in lo.log10().floor() as i32..=hi.log10().ceil() as i32 {
        for m in 1..=9u32 {
            // m·10^d via a division for negative d: 3·10⁻³ is 0.003, not 0.0030000000000000005.
            let v = if d < 0 {
                f64::from(m) / 10f64.powi(-d)
            } else {
                f64::from(m) * 10f64.powi(d)
            };
            if inside(v) {
                light.push(v);
                if labelled.contains(&m) {
                    bold.push(v);
                }
            }
        }
    }
    if bold.len() < 2 {
        // Narrower than one step of the mantissas: label the ends too.
        bold = light.clone();
        bold.insert(0, lo);
        bold.push(hi);
        bold.dedup();
    }
    (bold, light)
}

/// Draws one plot into `area`: the axes and the series, then the legend beside them
/// when it has a column of its own.
fn draw_plot<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    axes: &Axes,
    series: &[Series],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let split;
    let (chart_area, legend_area) = match axes.legend {
        Legend::Right(w) => {
            split = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(w));
            (&split.0, Some(&split.1))
        }
        Legend::Inside(_) => (area, None),
    };
    let mut builder = ChartBuilder::on(chart_area);
    builder
        .caption(&axes.title, (FONT, 17))
        .margin(PLOT_MARGIN)
        .margin_right(right_margin(chart_area, axes))
        .x_label_area_size(40)
        .y_label_area_size(Y_LABEL_AREA);
    let (x0, x1) = axes.x;
    let (y0, y1) = axes.y;
    match (axes.x_log, axes.y_log) {
        (false, false) => draw_chart(
            builder
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(plotting)?,
            axes,
            series,
        )?,
        (true, false) => draw_chart(
            builder
                .build_cartesian_2d(log_axis(axes.x), y0..y1)
                .map_err(plotting)?,
            axes,
            series,
        )?,
        (false, true) => draw_chart(
            builder
                .build_cartesian_2d(x0..x1, log_axis(axes.y))
                .map_err(plotting)?,
            axes,
            series,
        )?,
        (true, true) => draw_chart(
            builder
                .build_cartesian_2d(log_axis(axes.x), log_axis(axes.y))
                .map_err(plotting)?,
            axes,
            series,
        )?,
    }
    if let Some(area) = legend_area {
        draw_legend_column(area, series)?;
    }
    Ok(())
}

/// Margin of a plot on every side but the right (see [`right_margin`]).
const PLOT_MARGIN: u32 = 8;
/// Width of the y axis's tick labels and description, left of the plot.
const Y_LABEL_AREA: u32 = 64;
/// Tick labels' font size.
const TICK_PX: u32 = 13;
/// How many labels plotters puts on a linear axis (its default).
const LINEAR_LABELS: usize = 11;
/// The least height, in pixels, between the labels of a linear y axis.
const MIN_LABEL_GAP: usize = 24;

fn plotting<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow::anyhow!("plotting: {e:?}")
}

/// A log axis over `[lo, hi]` with the ticks of [`log_ticks`].
fn log_axis((lo, hi): (f64, f64)) -> WithKeyPoints<LogCoord<f64>> {
    let (bold, light) = log_ticks(lo, hi);
    (lo..hi)
        .log_scale()
        .with_key_points(bold)
        .with_light_points(light)
}

/// The values plotters labels on the x axis.
fn x_key_points(axes: &Axes) -> Vec<f64> {
    let (lo, hi) = axes.x;
    if axes.x_log {
        log_ticks(lo, hi).0
    } else {
        RangedCoordf64::from(lo..hi).key_points(BoldPoints(LINEAR_LABELS))
    }
}

/// The plot's right margin: [`PLOT_MARGIN`], or wider where the last x tick label,
/// centred on its tick, would otherwise run past the right edge and be cut off.
fn right_margin<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    axes: &Axes,
) -> u32 {
    let (lo, hi) = axes.x;
    let Some(&last) = x_key_points(axes).last() else {
        return PLOT_MARGIN;
    };
    let label = axes.x_ticks.label(last);
    let style = TextStyle::from((FONT, TICK_PX).into_font());
    let Ok((w, _)) = area.estimate_text_size(&label, &style) else {
        return PLOT_MARGIN;
    };
    // The tick's share of the plot's width that lies right of it.
    let beyond = if axes.x_log {
        (hi / last).ln() / (hi / lo).ln()
    } else {
        (hi - last) / (hi - lo)
    };
    if !(0.0..0.5).contains(&beyond) {
        return PLOT_MARGIN;
    }
    // With margin m the plot is (width − m) wide, `beyond` of it right of the tick, and
    // the label's right half (+2 px) must fit in that and m.
    let width = f64::from(
        area.dim_in_pixel()
            .0
            .saturating_sub(PLOT_MARGIN + Y_LABEL_AREA),
    );
    let m = (f64::from(w) / 2.0 + 2.0 - beyond * width) / (1.0 - beyond);
    (m.ceil().max(0.0) as u32).max(PLOT_MARGIN)
}

/// The mesh, every series and (inside the plot) the legend on a built chart.
fn draw_chart<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    axes: &Axes,
    series: &[Series],
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // Short panels get fewer y labels: at most one per MIN_LABEL_GAP pixels.
    let plot_h = chart.plotting_area().dim_in_pixel().1 as usize;
    let y_labels = (plot_h / MIN_LABEL_GAP).clamp(3, LINEAR_LABELS);
    chart
        .configure_mesh()
        .y_labels(y_labels)
        .x_label_formatter(&|v| axes.x_ticks.label(*v))
        .y_label_formatter(&|v| axes.y_ticks.label(*v))
        .x_desc(axes.x_label.as_str())
        .y_desc(axes.y_label.as_str())
        .label_style((FONT, TICK_PX))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plotting)?;
    let mut legend = false;
    for s in series {
        legend |= draw_line(&mut chart, s)?;
        legend |= draw_markers(&mut chart, s)?;
        draw_point_labels(&mut chart, s)?;
    }
    if let (true, Legend::Inside(position)) = (legend, &axes.legend) {
        chart
            .configure_series_labels()
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .position(position.clone())
            .draw()
            .map_err(plotting)?;
    }
    Ok(())
}

/// The finite stretches of `points`: a line breaks at every gap (NaN).
fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut runs = Vec::new();
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            run.push((x, y));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// The series' line, if it has one; true when it went into the legend.
fn draw_line<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    s: &Series,
) -> Result<bool>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    if !s.line {
        return Ok(false);
    }
    let style = series_style(s);
    let mut legend = false;
    for (i, r) in finite_runs(&s.points).into_iter().enumerate() {
        let a = chart
            .draw_series(LineSeries::new(r, style))
            .map_err(plotting)?;
        if i == 0 && !s.label.is_empty() {
            a.label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
            legend = true;
        }
    }
    Ok(legend)
}

/// The series' markers, if it has them; true when they went into the legend (a series
/// with a line is named by its line).
fn draw_markers<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    s: &Series,
) -> Result<bool>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let Some(marker) = s.marker else {
        return Ok(false);
    };
    let style = series_style(s);
    let pts: Vec<(f64, f64)> = s
        .points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let r = if s.faint { 2 } else { 3 };
    let a = chart
        .draw_series(pts.into_iter().map(|at| MarkerAt {
            marker,
            at,
            r,
            style,
        }))
        .map_err(plotting)?;
    if s.line || s.label.is_empty() {
        return Ok(false);
    }
    a.label(s.label.as_str()).legend(move |(x, y)| MarkerAt {
        marker,
        at: (x + 9, y),
        r: 3,
        style,
    });
    Ok(true)
}

/// The series' point labels, above and below the points in turn so that neighbours'
/// labels do not overprint.
fn draw_point_labels<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    s: &Series,
) -> Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let text = TextStyle::from((FONT, 12).into_font()).color(&s.colour);
    chart
        .draw_series(
            s.points
                .iter()
                .zip(&s.point_labels)
                .filter(|((x, y), l)| x.is_finite() && y.is_finite() && !l.is_empty())
                .enumerate()
                .map(|(i, (&p, l))| {
                    let dy = if i % 2 == 0 { -17 } else { 5 };
                    EmptyElement::at(p) + Text::new(l.clone(), (7, dy), text.clone())
                }),
        )
        .map_err(plotting)?;
    Ok(())
}

/// The legend in its own column ([`Legend::Right`]), below the caption; each entry
/// shows the series' line and its marker.
fn draw_legend_column<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    series: &[Series],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let text = TextStyle::from((FONT, 13).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let labelled = series.iter().filter(|s| !s.label.is_empty());
    for (i, s) in labelled.enumerate() {
        let y = 44 + 19 * i as i32;
        let style = series_style(s);
        if s.line {
            area.draw(&PathElement::new(vec![(2, y), (24, y)], style))
                .map_err(plotting)?;
        }
        if let Some(marker) = s.marker {
            let r = if marker == Marker::Ring { 4 } else { 3 };
            area.draw(&MarkerAt {
                marker,
                at: (13, y),
                r,
                style,
            })
            .map_err(plotting)?;
        }
        area.draw(&Text::new(s.label.clone(), (32, y), text.clone()))
            .map_err(plotting)?;
    }
    Ok(())
}

/// Plots stacked vertically on one page, each `panel_h` pixels tall, and writes the PNG.
pub fn plots(
    path: &Path,
    width: u32,
    panel_h: u32,
    panels: &[(Axes, Vec<Series>)],
    footer: &str,
) -> Result<()> {
    ensure_font()?;
    if panels.is_empty() {
        bail!("no plot to draw");
    }
    let footer_h = if footer.is_empty() {
        0
    } else {
        footer.lines().count() as u32 * 16 + 10
    };
    let height = panel_h * panels.len() as u32 + footer_h;
    let mut buf = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| anyhow::anyhow!("plotting: {e:?}"))?;
        let (top, bottom) = root.split_vertically(panel_h * panels.len() as u32);
        let areas = top.split_evenly((panels.len(), 1));
        for (area, (axes, series)) in areas.iter().zip(panels) {
            draw_plot(area, axes, series)?;
        }
        for (i, line) in footer.lines().enumerate() {
            bottom
                .draw(&Text::new(
                    line,
                    (12, 4 + 16 * i as i32),
                    (FONT, 12).into_font().color(&BLACK),
                ))
                .map_err(|e| anyhow::anyhow!("plotting: {e:?}"))?;
        }
        root.present()
            .with_context(|| format!("drawing {}", path.display()))?;
    }
    save_png(path, width as usize, height as usize, &buf)
}

/// Writes an RGB8 PNG atomically with the strongest compression (the figures are
/// committed, so bytes matter more than milliseconds).
pub fn save_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> Result<()> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    write_atomic(path, |out| {
        PngEncoder::new_with_quality(out, CompressionType::Best, FilterType::Adaptive)
            .write_image(
                rgb,
                width as u32,
                height as u32,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(std::io::Error::other)
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_axes_get_at_least_two_labels_inside_the_range() {
        for (lo, hi) in [
            (0.13, 0.49),
            (0.1, 0.5),
            (7e-4, 1.6e-3),
            (0.95, 1.05),
            (30.0, 20000.0),
            (0.01, 1000.0),
            (0.5, 20000.0),
        ] {
            let (bold, light) = log_ticks(lo, hi);
            assert!(bold.len() >= 2, "{lo}..{hi}: {bold:?}");
            for v in bold.iter().chain(&light) {
                assert!(
                    *v >= lo * 0.999_999 && *v <= hi * 1.000_001,
                    "{lo}..{hi}: {v}"
                );
            }
            assert!(bold.len() <= 12, "{lo}..{hi}: {bold:?}");
        }
        assert_eq!(log_ticks(30.0, 20000.0).0, vec![100.0, 1000.0, 10000.0]);
        assert_eq!(log_ticks(0.13, 0.49).0, vec![0.2, 0.3, 0.4]);
        assert_eq!(log_ticks(0.1, 0.9).0, vec![0.1, 0.2, 0.5]);
        assert_eq!(log_ticks(1.0, 1.0), (Vec::new(), Vec::new()));
    }

    #[test]
    fn si_ticks_read_in_engineering_units() {
        let hz = Ticks::si("Hz");
        let labels: Vec<String> = log_ticks(1e7, 1e10)
            .0
            .into_iter()
            .map(|v| hz.label(v))
            .collect();
        assert_eq!(labels, ["10 MHz", "100 MHz", "1 GHz", "10 GHz"]);
        assert_eq!(hz.label(0.5), "500 mHz");
        assert_eq!(hz.label(20000.0), "20 kHz");
        let mm = Ticks::Si {
            unit: "m",
            per_value: 1e-3,
        };
        let labels: Vec<String> = log_ticks(1e-3, 1e3)
            .0
            .into_iter()
            .map(|v| mm.label(v))
            .collect();
        assert_eq!(
            labels,
            ["1 µm", "10 µm", "100 µm", "1 mm", "10 mm", "100 mm", "1 m"]
        );
        assert_eq!(mm.label(0.25), "250 µm");
        assert_eq!(mm.label(-2.5), "-2.5 mm");
        assert_eq!(mm.label(0.0), "0 m");
        let um = Ticks::Si {
            unit: "m",
            per_value: 1e-6,
        };
        assert_eq!(um.label(1e-4), "100 pm");
        assert_eq!(um.label(30.0), "30 µm");
        assert_eq!(Ticks::Plain.label(1000.0), "1000");
        assert_eq!(Ticks::Plain.label(0.01), "0.01");
    }
}
