//! The demo's PNG figures, after the paper's: the LM iterations (Fig. 8), the point
//! deviations of ceiling and wall (Fig. 9), the top view of the lab with the
//! trajectories (Fig. 11) and the room dimensions' boxplots (Fig. 12).
//!
//! Each figure is drawn by plotters into an RGB buffer and encoded by `png`; text uses
//! the DejaVu Sans bundled in `assets/fonts/` (through ab_glyph), so nothing here needs
//! a system font library. The inputs are plain data, filled by the caller (the demo)
//! from the crates' reports; every file is written under `NAME.partial` and renamed when
//! complete.

use std::io::BufWriter;
use std::path::Path;
use std::sync::Once;

use anyhow::Context;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use scantwin_core::planes::Spread;

use crate::output::Staged;

/// DejaVu Sans 2.37 (licence: `assets/fonts/LICENSE-DejaVu.txt`).
const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
/// The family name the figures ask plotters for.
const FAMILY: &str = "sans-serif";

const TITLE: u32 = 26;
const LABEL: u32 = 18;
const AXIS: u32 = 20;

/// Truth, odometry, EKF; nominal, calibrated; α, β, γ.
const GREEN: RGBColor = RGBColor(0x2C, 0xA0, 0x2C);
const RED_: RGBColor = RGBColor(0xD6, 0x27, 0x28);
const BLUE_: RGBColor = RGBColor(0x1F, 0x77, 0xB4);
const ORANGE: RGBColor = RGBColor(0xFF, 0x7F, 0x0E);
const PURPLE: RGBColor = RGBColor(0x94, 0x67, 0xBD);
const GREY: RGBColor = RGBColor(0x55, 0x55, 0x55);
const MAGENTA_: RGBColor = RGBColor(0xE3, 0x37, 0xC2);
/// The fine grid lines.
const FINE_GRID: RGBColor = RGBColor(0xEE, 0xEE, 0xEE);
/// Colours of the series of a panel, in order.
const SERIES: [RGBColor; 4] = [RED_, BLUE_, ORANGE, PURPLE];

/// The LM calibration's outer iterations (Fig. 8).
#[derive(Debug, Clone, PartialEq)]
pub struct LmHistory {
    /// RMS residual of each iteration's association at its starting angles, m.
    pub rmse_m: Vec<f64>,
    /// The angles (α, β, γ) at the start of each iteration, rad.
    pub angles_rad: Vec<[f64; 3]>,
    /// The true angles, drawn as dashed lines (simulation only), rad.
    pub truth_rad: Option<[f64; 3]>,
}

/// The signed distances of one plane's inliers to it, for one mount.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviationSeries {
    /// Legend text, e.g. `nominal mount`.
    pub label: String,
    /// Signed distances, m.
    pub deviations_m: Vec<f64>,
}

/// One surface of Fig. 9 with a histogram per series.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviationPanel {
    /// The surface, e.g. `ceiling`.
    pub surface: String,
    /// Histograms over `[-range_m, range_m]` (the inlier threshold), m.
    pub range_m: f64,
    /// One histogram each, overlaid.
    pub series: Vec<DeviationSeries>,
}

/// One dimension of Fig. 12: a boxplot per cloud and the truth.
#[derive(Debug, Clone, PartialEq)]
pub struct DimensionPanel {
    /// `L1`, `L2`, `L3`.
    pub name: String,
    /// The true distance, m.
    pub truth_m: Option<f64>,
    /// (label, the pair distances' spread in m), one box each.
    pub boxes: Vec<(String, Spread)>,
}

/// A trajectory in the plane, for Fig. 11.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Legend text.
    pub label: String,
    /// (x, y) in the world, m.
    pub points_m: Vec<[f64; 2]>,
}

/// The top view (Fig. 11): cloud points between two heights and the trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct TopView {
    /// Cloud points in the world, m.
    pub points_m: Vec<[f32; 3]>,
    /// Only points with `lo ≤ z ≤ hi` are drawn (at most [`TOP_VIEW_POINTS`], evenly
    /// subsampled), coloured by z over that range, m (leave out floor and ceiling,
    /// which would hide everything else).
    pub heights_m: (f64, f64),
    /// Truth, odometry, EKF, in that order: black (wide, underneath), red, magenta;
    /// any further ones orange, purple.
    pub tracks: Vec<Track>,
}

/// Most cloud points the top view draws.
pub const TOP_VIEW_POINTS: usize = 250_000;

/// Fig. 8: the RMS residual (top) and the three angles (bottom) against the outer
/// iteration, the true angles dashed.
pub fn lm_history(path: &Path, history: &LmHistory) -> anyhow::Result<()> {
    let n = history.rmse_m.len().min(history.angles_rad.len());
    anyhow::ensure!(n > 0, "{}: no iterations to plot", path.display());
    render(path, (1000, 900), |root| {
        let (top, bottom) = root.split_vertically(400);
        let (x0, x1) = (-0.3, (n as f64 - 0.7).max(0.3));
        let rmse_mm: Vec<(f64, f64)> = history.rmse_m[..n]
            .iter()
            .enumerate()
            .map(|(k, r)| (k as f64, r * 1e3))
            .collect();
        let y_max = rmse_mm.iter().map(|p| p.1).fold(0.0, f64::max);
        let mut chart = ChartBuilder::on(&top)
            .caption(
                "LM calibration: residual per outer iteration",
                (FAMILY, TITLE),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, 0.0..nice_max(y_max))?;
        chart
            .configure_mesh()
            .light_line_style(FINE_GRID)
            .x_desc("outer iteration")
            .y_desc("RMS residual (mm)")
            .y_label_formatter(&|v: &f64| format!("{v:.0}"))
            .x_labels(n.min(12) + 1)
            .x_label_formatter(&integer_label)
            .label_style((FAMILY, LABEL))
            .axis_desc_style((FAMILY, AXIS))
            .draw()?;
        chart.draw_series(LineSeries::new(
            rmse_mm.iter().copied(),
            GREY.stroke_width(2),
        ))?;
        chart.draw_series(rmse_mm.iter().map(|&p| Circle::new(p, 4, GREY.filled())))?;

        let angles_mrad: Vec<[f64; 3]> = history.angles_rad[..n]
            .iter()
            .map(|a| a.map(|v| v * 1e3))
            .collect();
        let truth_mrad = history.truth_rad.map(|t| t.map(|v| v * 1e3));
        let values = angles_mrad
            .iter()
            .flatten()
            .chain(truth_mrad.iter().flatten())
            .copied();
        let (lo, hi) = padded_range(values, 0.08, 1.0);
        // Headroom for the legend above the lines.
        let hi = hi + 0.45 * (hi - lo);
        let mut chart = ChartBuilder::on(&bottom)
            .caption("mount angles per outer iteration", (FAMILY, TITLE))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, lo..hi)?;
        chart
            .configure_mesh()
            .light_line_style(FINE_GRID)
            .x_desc("outer iteration")
            .y_desc("angle (mrad)")
            .y_label_formatter(&|v: &f64| format!("{v:.0}"))
            .x_labels(n.min(12) + 1)
            .x_label_formatter(&integer_label)
            .label_style((FAMILY, LABEL))
            .axis_desc_style((FAMILY, AXIS))
            .draw()?;
        let colours = [RED_, BLUE_, GREEN];
        for (k, name) in ["α (yaw)", "β (pitch)", "γ (roll)"].iter().enumerate() {
            let colour = colours[k];
            let line: Vec<(f64, f64)> = angles_mrad
                .iter()
                .enumerate()
                .map(|(i, a)| (i as f64, a[k]))
                .collect();
            chart
                .draw_series(LineSeries::new(
                    line.iter().copied(),
                    colour.stroke_width(2),
                ))?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2))
                });
            chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
            if let Some(truth) = truth_mrad {
                chart.draw_series(DashedLineSeries::new(
                    [(x0, truth[k]), (x1, truth[k])],
                    10,
                    6,
                    colour.stroke_width(1),
                ))?;
            }
        }
        if truth_mrad.is_some() {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), u32>>())?
                .label("true angle (dashed)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], GREY.stroke_width(1)));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

/// Fig. 9: per surface, the histograms of its inliers' signed distances (mm), one per
/// series, as the percentage of that series' inliers in each 2 mm bin.
pub fn deviation_histograms(path: &Path, panels: &[DeviationPanel]) -> anyhow::Result<()> {
    anyhow::ensure!(
        !panels.is_empty(),
        "{}: no surfaces to plot",
        path.display()
    );
    let width = 620 * panels.len() as u32;
    render(path, (width, 560), |root| {
        for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(panels) {
            let range_mm = panel.range_m * 1e3;
            let bin_mm = (range_mm / 25.0).max(0.1);
            let bins = (2.0 * range_mm / bin_mm).round() as usize;
            let histograms: Vec<Vec<f64>> = panel
                .series
                .iter()
                .map(|s| histogram_percent(&s.deviations_m, -range_mm, bin_mm, bins))
                .collect();
            let y_max = histograms.iter().flatten().copied().fold(0.0, f64::max);
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{}: inliers' distance to the fitted plane", panel.surface),
                    (FAMILY, 22),
                )
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(-range_mm..range_mm, 0.0..(1.3 * nice_max(y_max)))?;
            chart
                .configure_mesh()
                .light_line_style(FINE_GRID)
                .x_desc("signed distance (mm)")
                .x_label_formatter(&|v: &f64| format!("{v:.0}"))
                .y_desc("inliers per bin (%)")
                .label_style((FAMILY, LABEL))
                .axis_desc_style((FAMILY, AXIS))
                .draw()?;
            for (k, (series, histogram)) in panel.series.iter().zip(&histograms).enumerate() {
                let colour = SERIES[k % SERIES.len()];
                chart.draw_series(histogram.iter().enumerate().map(|(b, &v)| {
                    let x0 = -range_mm + b as f64 * bin_mm;
                    Rectangle::new([(x0, 0.0), (x0 + bin_mm, v)], colour.mix(0.25).filled())
                }))?;
                let mut outline = vec![(-range_mm, 0.0)];
                for (b, &v) in histogram.iter().enumerate() {
                    let x0 = -range_mm + b as f64 * bin_mm;
                    outline.push((x0, v));
                    outline.push((x0 + bin_mm, v));
                }
                outline.push((range_mm, 0.0));
                let rms_mm = rms(&series.deviations_m) * 1e3;
                chart
                    .draw_series(LineSeries::new(outline, colour.stroke_width(2)))?
                    .label(format!(
                        "{}: RMS {rms_mm:.1} mm, {} points",
                        series.label,
                        series.deviations_m.len()
                    ))
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 20, y + 6)], colour.mix(0.5).filled())
                    });
            }
            legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        }
        Ok(())
    })
}

/// Fig. 12: per dimension, a boxplot of each cloud's pair distances (box: quartiles,
/// bar: median, whiskers: Tukey's 1.5 IQR, ×: the extremes, the median's value above)
/// and the truth, dashed.
pub fn dimension_boxplots(path: &Path, panels: &[DimensionPanel]) -> anyhow::Result<()> {
    anyhow::ensure!(
        !panels.is_empty(),
        "{}: no dimensions to plot",
        path.display()
    );
    let width = 420 * panels.len() as u32;
    render(path, (width, 640), |root| {
        let (title, body) = root.split_vertically(80);
        let (heading, note) = title.split_vertically(45);
        heading.titled(
            "Room dimensions: distances between opposite planes' inliers",
            (FAMILY, TITLE),
        )?;
        note.titled(
            "box: quartiles, bar: median (value above), whiskers: 1.5 IQR, ×: extremes; \
             dashed: truth",
            (FAMILY, LABEL),
        )?;
        for (area, panel) in body.split_evenly((1, panels.len())).iter().zip(panels) {
            let values = panel
                .boxes
                .iter()
                .flat_map(|(_, s)| [s.min, s.max, s.q1, s.q3])
                .chain(panel.truth_m);
            let (lo, hi) = padded_range(values, 0.06, 0.002);
            // Headroom for the medians' values above the top extremes.
            let hi = hi + 0.08 * (hi - lo);
            let boxes = panel.boxes.len().max(1);
            let labels: Vec<String> = panel.boxes.iter().map(|(l, _)| l.clone()).collect();
            let x_label = move |x: &f64| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 {
                    labels.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            };
            let caption = match panel.truth_m {
                Some(truth) => format!("{}: truth {truth:.3} m", panel.name),
                None => panel.name.clone(),
            };
            let (x0, x1) = (-0.6, boxes as f64 - 0.4);
            let mut chart = ChartBuilder::on(area)
                .caption(caption, (FAMILY, 22))
                .margin(15)
                .x_label_area_size(40)
                .y_label_area_size(85)
                .build_cartesian_2d(x0..x1, lo..hi)?;
            chart
                .configure_mesh()
                .light_line_style(FINE_GRID)
                .disable_x_mesh()
                .x_labels(2 * boxes + 1)
                .x_label_formatter(&x_label)
                .y_desc(format!("{} (m)", panel.name))
                .y_label_formatter(&|v: &f64| format!("{v:.3}"))
                .label_style((FAMILY, LABEL))
                .axis_desc_style((FAMILY, AXIS))
                .draw()?;
            if let Some(truth) = panel.truth_m {
                chart.draw_series(DashedLineSeries::new(
                    [(x0, truth), (x1, truth)],
                    10,
                    6,
                    GREEN.stroke_width(2),
                ))?;
            }
            for (k, (_, s)) in panel.boxes.iter().enumerate() {
                let colour = SERIES[k % SERIES.len()];
                let x = k as f64;
                let (half, cap) = (0.2, 0.1);
                chart.draw_series([
                    Rectangle::new(
                        [(x - half, s.q1), (x + half, s.q3)],
                        colour.mix(0.25).filled(),
                    ),
                    Rectangle::new([(x - half, s.q1), (x + half, s.q3)], colour.stroke_width(2)),
                ])?;
                chart.draw_series(
                    [
                        vec![(x - half, s.median), (x + half, s.median)],
                        vec![(x, s.q3), (x, s.whisker_high)],
                        vec![(x, s.q1), (x, s.whisker_low)],
                        vec![(x - cap, s.whisker_high), (x + cap, s.whisker_high)],
                        vec![(x - cap, s.whisker_low), (x + cap, s.whisker_low)],
                    ]
                    .into_iter()
                    .enumerate()
                    .map(|(i, line)| {
                        PathElement::new(line, colour.stroke_width(if i == 0 { 4 } else { 2 }))
                    }),
                )?;
                chart.draw_series(
                    [s.min, s.max]
                        .into_iter()
                        .map(|v| Cross::new((x, v), 6, colour.stroke_width(2))),
                )?;
                let above = (FAMILY, 16)
                    .into_font()
                    .color(&colour)
                    .pos(Pos::new(HPos::Center, VPos::Bottom));
                chart.draw_series(std::iter::once(
                    EmptyElement::at((x, s.max))
                        + Text::new(format!("{:.4} m", s.median), (0, -12), above),
                ))?;
            }
        }
        Ok(())
    })
}

/// Fig. 11: the cloud seen from above (x right, y up, equal scales), coloured by
/// height, with the trajectories on top and a colour bar.
pub fn top_view(path: &Path, view: &TopView) -> anyhow::Result<()> {
    let (z_lo, z_hi) = view.heights_m;
    anyhow::ensure!(
        z_hi > z_lo,
        "{}: empty height window {z_lo}..{z_hi} m",
        path.display()
    );
    let mut shown: Vec<[f32; 3]> = view
        .points_m
        .iter()
        .copied()
        .filter(|p| (z_lo..=z_hi).contains(&f64::from(p[2])))
        .collect();
    let stride = shown.len().div_ceil(TOP_VIEW_POINTS).max(1);
    if stride > 1 {
        shown = shown.into_iter().step_by(stride).collect();
    }
    // Low first, so the tops of walls and furniture are what one sees from above.
    shown.sort_by(|a, b| a[2].total_cmp(&b[2]));
    let xy = shown
        .iter()
        .map(|p| [f64::from(p[0]), f64::from(p[1])])
        .chain(view.tracks.iter().flat_map(|t| t.points_m.iter().copied()));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for [x, y] in xy {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    anyhow::ensure!(x1 >= x0, "{}: nothing to plot", path.display());
    let pad = 0.03 * (x1 - x0).max(y1 - y0).max(0.1);
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    // Equal scales: the plot's pixels follow the extent.
    let (plot_w, left, right, top, bottom) = (1200.0, 80.0, 150.0, 60.0, 60.0);
    let plot_h = (plot_w * (y1 - y0) / (x1 - x0)).clamp(200.0, 1400.0);
    let size = (
        (plot_w + left + right) as u32,
        (plot_h + top + bottom) as u32,
    );
    render(path, size, |root| {
        let (main, bar) = root.split_horizontally(size.0 - 110);
        let mut chart = ChartBuilder::on(&main)
            .caption(
                "Lab from above: cloud coloured by height, and the trajectories",
                (FAMILY, TITLE),
            )
            .margin(10)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FAMILY, LABEL))
            .axis_desc_style((FAMILY, AXIS))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        // 2 × 2 px dots.
        chart.draw_series(shown.iter().map(|p| {
            EmptyElement::at((f64::from(p[0]), f64::from(p[1])))
                + Rectangle::new(
                    [(0, 0), (1, 1)],
                    height_colour(f64::from(p[2]), z_lo, z_hi).filled(),
                )
        }))?;
        let styles = [
            (BLACK, 6),
            (RED_, 2),
            (MAGENTA_, 2),
            (ORANGE, 2),
            (PURPLE, 2),
        ];
        for (k, track) in view.tracks.iter().enumerate() {
            let (colour, width) = styles[k % styles.len()];
            chart
                .draw_series(LineSeries::new(
                    track.points_m.iter().map(|p| (p[0], p[1])),
                    colour.stroke_width(width),
                ))?
                .label(&track.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(width))
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;

        let mut scale = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(60)
            .margin_right(50)
            .y_label_area_size(0)
            .right_y_label_area_size(50)
            .build_cartesian_2d(0.0..1.0, z_lo..z_hi)?;
        scale
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("height (m)")
            .y_label_formatter(&|v: &f64| format!("{v:.1}"))
            .label_style((FAMILY, LABEL))
            .axis_desc_style((FAMILY, AXIS))
            .draw()?;
        let steps = 100;
        scale.draw_series((0..steps).map(|i| {
            let a = z_lo + (z_hi - z_lo) * i as f64 / steps as f64;
            let b = z_lo + (z_hi - z_lo) * (i + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                height_colour(0.5 * (a + b), z_lo, z_hi).filled(),
            )
        }))?;
        Ok(())
    })
}

/// Viridis (dark violet low → teal → yellow high), linear between five of its stops:
/// it keeps clear of the trajectories' black, red and magenta.
fn height_colour(z: f64, lo: f64, hi: f64) -> RGBColor {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = ((z - lo) / (hi - lo)).clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f64;
    let c = |i: usize| (STOPS[k][i] + f * (STOPS[k + 1][i] - STOPS[k][i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// Draws into a white `size` canvas and writes the PNG at `path`.
fn render(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    register_font();
    let mut rgb = vec![0_u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root).with_context(|| format!("{}: drawing", path.display()))?;
        root.present()?;
    }
    let staged = Staged::new(path.to_owned());
    let file = std::fs::File::create(staged.staging())
        .with_context(|| format!("{}: cannot create", path.display()))?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), size.0, size.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .with_context(|| format!("{}: cannot write", path.display()))?;
    writer
        .write_image_data(&rgb)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    writer
        .finish()
        .with_context(|| format!("{}: cannot write", path.display()))?;
    staged.commit()?;
    Ok(())
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font is valid (a test draws every figure); if it were not, text
        // would be missing and plotters would report the font error when drawing.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// The charts of this module: f64 × f64.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(GREY)
        .label_font((FAMILY, LABEL))
        .draw()?;
    Ok(())
}

/// Tick labels of an iteration axis: integers only.
fn integer_label(x: &f64) -> String {
    let k = x.round();
    if (x - k).abs() < 1e-6 && k >= 0.0 {
        format!("{k:.0}")
    } else {
        String::new()
    }
}

/// `100 · count / total` per bin of `[start_mm + k·bin_mm, start_mm + (k+1)·bin_mm)`
/// (the last bin closed); values outside all bins count in the total only.
fn histogram_percent(deviations_m: &[f64], start_mm: f64, bin_mm: f64, bins: usize) -> Vec<f64> {
    let mut counts = vec![0_usize; bins];
    let end_mm = start_mm + bins as f64 * bin_mm;
    for d in deviations_m {
        let mm = d * 1e3;
        if (start_mm..=end_mm).contains(&mm) {
            let k = (((mm - start_mm) / bin_mm) as usize).min(bins.saturating_sub(1));
            counts[k] += 1;
        }
    }
    let total = deviations_m.len().max(1) as f64;
    counts.iter().map(|&c| 100.0 * c as f64 / total).collect()
}

fn rms(values: &[f64]) -> f64 {
    (values.iter().map(|v| v * v).sum::<f64>() / values.len().max(1) as f64).sqrt()
}

/// A little above `max` (the top of a count or residual axis); 1 for nothing.
fn nice_max(max: f64) -> f64 {
    if max > 0.0 && max.is_finite() {
        max * 1.15
    } else {
        1.0
    }
}

/// The range of `values` widened by `fraction` of its span on each side, at least
/// `min_span` wide.
fn padded_range(values: impl Iterator<Item = f64>, fraction: f64, min_span: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (-min_span, min_span);
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * (1.0 + 2.0 * fraction)).max(0.5 * min_span);
    (mid - half, mid + half)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decodes the PNG at `path`: (width, height, RGB bytes).
    fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
        let file = std::fs::File::open(path).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    /// The figure decodes, has the size it was drawn at, is not blank, has text (dark
    /// pixels) and the colour `colour` somewhere (a series was drawn).
    fn check(path: &Path, colour: RGBColor) -> (u32, u32) {
        assert!(path.is_file(), "{} missing", path.display());
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        assert!(!Path::new(&partial).exists(), "staging file left behind");
        let (width, height, rgb) = decode(path);
        assert_eq!(rgb.len(), width as usize * height as usize * 3);
        let pixels: Vec<&[u8]> = rgb.chunks_exact(3).collect();
        let white = pixels.iter().filter(|p| **p == [255, 255, 255]).count();
        assert!(white < pixels.len(), "blank figure");
        let dark = pixels.iter().filter(|p| p.iter().all(|&c| c < 60)).count();
        assert!(dark > 500, "{dark} dark pixels: no text or axes?");
        let RGBColor(r, g, b) = colour;
        assert!(
            pixels.iter().any(|p| **p == [r, g, b]),
            "no pixel of the series colour {colour:?}"
        );
        (width, height)
    }

    fn spread(median: f64, half_iqr: f64) -> Spread {
        Spread {
            count: 100,
            min: median - 4.0 * half_iqr,
            q1: median - half_iqr,
            median,
            q3: median + half_iqr,
            max: median + 5.0 * half_iqr,
            whisker_low: median - 3.0 * half_iqr,
            whisker_high: median + 3.0 * half_iqr,
        }
    }

    #[test]
    fn every_figure_renders_to_a_png_that_is_not_blank() {
        let dir = tempfile::tempdir().unwrap();

        let lm = dir.path().join("lm.png");
        lm_history(
            &lm,
            &LmHistory {
                rmse_m: vec![0.05, 0.012, 0.004, 0.0039],
                angles_rad: vec![
                    [0.0, 0.0, 0.0],
                    [-0.004, 0.010, 0.030],
                    [-0.0057, 0.0125, 0.0354],
                    [-0.0058, 0.0126, 0.0355],
                ],
                truth_rad: Some([-0.0058, 0.0126, 0.0355]),
            },
        )
        .unwrap();
        assert_eq!(check(&lm, RED_), (1000, 900));

        let deviation = dir.path().join("deviation.png");
        let wobble = |scale: f64| -> Vec<f64> {
            (0..2000)
                .map(|i| scale * ((f64::from(i) * 0.37).sin() + (f64::from(i) * 0.11).cos()))
                .collect()
        };
        let panel = |surface: &str| DeviationPanel {
            surface: surface.to_owned(),
            range_m: 0.05,
            series: vec![
                DeviationSeries {
                    label: "nominal mount".to_owned(),
                    deviations_m: wobble(0.02),
                },
                DeviationSeries {
                    label: "calibrated mount".to_owned(),
                    deviations_m: wobble(0.005),
                },
            ],
        };
        deviation_histograms(&deviation, &[panel("ceiling"), panel("wall_y_min")]).unwrap();
        assert_eq!(check(&deviation, BLUE_), (1240, 560));

        let dimensions = dir.path().join("dimensions.png");
        let panels: Vec<DimensionPanel> = [("L1", 10.33), ("L2", 5.85), ("L3", 2.35)]
            .iter()
            .map(|&(name, truth)| DimensionPanel {
                name: name.to_owned(),
                truth_m: Some(truth),
                boxes: vec![
                    ("nominal".to_owned(), spread(truth + 0.01, 0.01)),
                    ("calibrated".to_owned(), spread(truth - 0.002, 0.004)),
                ],
            })
            .collect();
        dimension_boxplots(&dimensions, &panels).unwrap();
        assert_eq!(check(&dimensions, GREEN), (1260, 640));

        let top = dir.path().join("top.png");
        let mut points = Vec::new();
        for i in 0..400 {
            let t = f64::from(i) / 400.0;
            for z in [0.0, 0.5, 1.0, 2.0, 2.35] {
                points.push([(10.0 * t) as f32, 0.0, z as f32]);
                points.push([(10.0 * t) as f32, 5.0, z as f32]);
                points.push([0.0, (5.0 * t) as f32, z as f32]);
            }
        }
        let square = |offset: f64| Track {
            label: format!("track {offset}"),
            points_m: vec![
                [1.0 + offset, 1.0],
                [9.0, 1.0 + offset],
                [9.0, 4.0],
                [1.0, 4.0],
                [1.0 + offset, 1.0],
            ],
        };
        top_view(
            &top,
            &TopView {
                points_m: points,
                heights_m: (0.05, 2.3),
                tracks: vec![square(0.0), square(0.1), square(0.2)],
            },
        )
        .unwrap();
        let (width, height) = check(&top, RED_);
        assert_eq!(width, 1430);
        assert!(height > 500 && height < 900, "{height}: not to scale");
    }

    #[test]
    fn empty_inputs_are_refused_with_the_file_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("empty.png");
        let empty = LmHistory {
            rmse_m: vec![],
            angles_rad: vec![],
            truth_rad: None,
        };
        let err = lm_history(&path, &empty).unwrap_err().to_string();
        assert!(err.contains("empty.png"), "{err}");
        assert!(deviation_histograms(&path, &[]).is_err());
        assert!(dimension_boxplots(&path, &[]).is_err());
        assert!(!path.exists());
    }

    #[test]
    fn histogram_bins_count_percent_and_clamp_the_top_edge() {
        let h = histogram_percent(&[-0.004, -0.001, 0.001, 0.004, 0.01], -4.0, 2.0, 4);
        assert_eq!(h, vec![20.0, 20.0, 20.0, 20.0]);
        assert_eq!(histogram_percent(&[], -4.0, 2.0, 2), vec![0.0, 0.0]);
        assert_eq!(integer_label(&2.0), "2");
        assert_eq!(integer_label(&2.5), "");
        assert_eq!(padded_range([1.0, 3.0].into_iter(), 0.5, 0.0), (0.0, 4.0));
    }
}
