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

/// Lays rows of tiles out on a white page: a heading, each tile under its title, a
/// colour bar under each row, and writes the PNG (atomically).
pub fn composite(path: &Path, heading: &str, rows: &[Row], footer: &str) -> Result<()> {
    ensure_font()?;
    let title_lines = |t: &Tile| t.title.lines().count().max(1);
    let row_title_h = |r: &Row| r.tiles.iter().map(title_lines).max().unwrap_or(1) * TITLE_LINE;
    let row_w = |r: &Row| -> usize {
        r.tiles.iter().map(|t| t.image.width).sum::<usize>() + GAP * r.tiles.len().saturating_sub(1)
    };
    let row_h = |r: &Row| -> usize {
        row_title_h(r)
            + r.tiles.iter().map(|t| t.image.height).max().unwrap_or(0)
            + if r.bar.is_some() { BAR_BLOCK } else { 0 }
    };
    let heading_h = 28;
    let footer_h = if footer.is_empty() {
        0
    } else {
        footer.lines().count() * 16 + 6
    };
    let width = 2 * MARGIN + rows.iter().map(row_w).max().unwrap_or(0).max(360);
    let height =
        2 * MARGIN + heading_h + rows.iter().map(|r| row_h(r) + GAP).sum::<usize>() + footer_h;
    let mut buf = vec![255u8; width * height * 3];

    // Raster content first (tiles, colour ramps), text after, on top.
    let mut texts: Vec<Label> = Vec::new();
    texts.push((
        heading.to_string(),
        (MARGIN as i32, MARGIN as i32),
        18,
        None,
    ));
    let mut y = MARGIN + heading_h;
    for row in rows {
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
            blit(&mut buf, width, &tile.image, x, y + title_h);
            x += tile.image.width + GAP;
        }
        let mut ry = y + title_h + row.tiles.iter().map(|t| t.image.height).max().unwrap_or(0);
        if let Some(bar) = &row.bar {
            let bar_x = MARGIN;
            let bar_w = row_w(row).max(200);
            let bar_y = ry + 12;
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
            ry += BAR_BLOCK;
        }
        y = ry + GAP;
    }
    for (i, line) in footer.lines().enumerate() {
        texts.push((
            line.to_string(),
            (MARGIN as i32, (y + i * 16) as i32),
            12,
            None,
        ));
    }
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (width as u32, height as u32)).into_drawing_area();
        for (s, pos, size, h) in &texts {
            let style = TextStyle::from((FONT, *size).into_font()).color(&BLACK);
            let style = match h {
                Some(h) => style.pos(Pos::new(*h, VPos::Top)),
                None => style,
            };
            root.draw(&Text::new(s.as_str(), *pos, style))
                .map_err(|e| anyhow::anyhow!("drawing text: {e}"))?;
        }
        root.present()
            .map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))?;
    }
    save_png(path, width, height, &buf)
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

/// Draws one plot into `area`.
fn draw_plot<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    axes: &Axes,
    series: &[Series],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow::anyhow!("plotting: {e:?}");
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
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(64);
    macro_rules! finish {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .x_desc(axes.x_label.as_str())
                .y_desc(axes.y_label.as_str())
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 14))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            let mut legend = false;
            for s in series {
                let style = series_style(s);
                if s.line {
                    // Break the line at gaps (NaN).
                    let mut run: Vec<(f64, f64)> = Vec::new();
                    let mut runs = Vec::new();
                    for &(x, y) in &s.points {
                        if x.is_finite() && y.is_finite() {
                            run.push((x, y));
                        } else if !run.is_empty() {
                            runs.push(std::mem::take(&mut run));
                        }
                    }
                    if !run.is_empty() {
                        runs.push(run);
                    }
                    for (i, r) in runs.into_iter().enumerate() {
                        let a = chart.draw_series(LineSeries::new(r, style)).map_err(err)?;
                        if i == 0 && !s.label.is_empty() {
                            let legend_style = style;
                            a.label(s.label.as_str()).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 18, y)], legend_style)
                            });
                            legend = true;
                        }
                    }
                }
                if let Some(m) = s.marker {
                    let pts: Vec<(f64, f64)> = s
                        .points
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect();
                    let r = if s.faint { 2 } else { 3 };
                    let a = chart
                        .draw_series(pts.into_iter().map(|at| MarkerAt {
                            marker: m,
                            at,
                            r,
                            style,
                        }))
                        .map_err(err)?;
                    if !s.line && !s.label.is_empty() {
                        a.label(s.label.as_str()).legend(move |(x, y)| MarkerAt {
                            marker: m,
                            at: (x + 9, y),
                            r: 3,
                            style,
                        });
                        legend = true;
                    }
                }
                let text = TextStyle::from((FONT, 12).into_font()).color(&s.colour);
                chart
                    .draw_series(
                        s.points
                            .iter()
                            .zip(&s.point_labels)
                            .filter(|((x, y), l)| x.is_finite() && y.is_finite() && !l.is_empty())
                            .enumerate()
                            // Above and below the points in turn, so that neighbours'
                            // labels do not overprint.
                            .map(|(i, (&p, l))| {
                                let dy = if i % 2 == 0 { -17 } else { 5 };
                                EmptyElement::at(p) + Text::new(l.clone(), (7, dy), text.clone())
                            }),
                    )
                    .map_err(err)?;
            }
            if let (true, Legend::Inside(position)) = (legend, &axes.legend) {
                chart
                    .configure_series_labels()
                    .label_font((FONT, 13))
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(180, 180, 180))
                    .position(position.clone())
                    .draw()
                    .map_err(err)?;
            }
        }};
    }
    let (x0, x1) = axes.x;
    let (y0, y1) = axes.y;
    let log = |(lo, hi): (f64, f64)| {
        let (bold, light) = log_ticks(lo, hi);
        (lo..hi)
            .log_scale()
            .with_key_points(bold)
            .with_light_points(light)
    };
    match (axes.x_log, axes.y_log) {
        (false, false) => finish!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?),
        (true, false) => finish!(
            builder
                .build_cartesian_2d(log(axes.x), y0..y1)
                .map_err(err)?
        ),
        (false, true) => finish!(
            builder
                .build_cartesian_2d(x0..x1, log(axes.y))
                .map_err(err)?
        ),
        (true, true) => finish!(
            builder
                .build_cartesian_2d(log(axes.x), log(axes.y))
                .map_err(err)?
        ),
    }
    if let Some(area) = legend_area {
        // Below the caption; each entry shows the series' line and its marker.
        let text = TextStyle::from((FONT, 13).into_font())
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        let labelled = series.iter().filter(|s| !s.label.is_empty());
        for (i, s) in labelled.enumerate() {
            let y = 44 + 19 * i as i32;
            let style = series_style(s);
            if s.line {
                area.draw(&PathElement::new(vec![(2, y), (24, y)], style))
                    .map_err(err)?;
            }
            if let Some(marker) = s.marker {
                let r = if marker == Marker::Ring { 4 } else { 3 };
                area.draw(&MarkerAt {
                    marker,
                    at: (13, y),
                    r,
                    style,
                })
                .map_err(err)?;
            }
            area.draw(&Text::new(s.label.clone(), (32, y), text.clone()))
                .map_err(err)?;
        }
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
}
