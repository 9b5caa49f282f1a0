//! `rmp-cli plot`: a picture of a reduced trajectory (an rmp MCAP, CSV or
//! Parquet output, read by [`rmp_reduce::input::reduced`]), drawn with plotters
//! as PNG or SVG: the CoM and CoP ground tracks, and over time the leg length
//! `r_l`, the leg's tilt from the vertical `pi/2 - theta` (signed: `theta` is
//! its elevation, `phi` held near upright), the ellipsoid's semi-axes (along
//! the principal axes, as the outputs have them) and `|k_G|`.
//!
//! The text is set in the embedded DejaVu Sans (`fonts/`), so that no system
//! font library or font file is needed. Long series are thinned to at most
//! [`MAX_POINTS`] points per line, keeping each bucket's extremes
//! ([`TRACK_POINTS`] for the ground tracks); NaN (the CoP and leg in flight)
//! breaks a line instead of being drawn across. Lines are one pixel wide:
//! plotters joins wider lines with unlimited miters, which spike out of the
//! chart where a thinned series zigzags.

use std::fs::File;
use std::io::Write;
use std::ops::Range;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use rmp_reduce::input::reduced::{read_columns, Reduced};
use rmp_reduce::output::AtomicFile;

use crate::cli::PlotArgs;
use crate::exit::Status;

/// DejaVu Sans (Bitstream Vera license, `fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Points drawn per line over time at most (a bucket keeps its minimum and maximum).
pub const MAX_POINTS: usize = 4000;

/// Points drawn per ground track at most (every k-th sample: a track may
/// loop many times over the same ground).
pub const TRACK_POINTS: usize = 20_000;

/// The columns the picture needs, in this order.
const COLUMNS: [&str; 12] = [
    "com_x",
    "com_y",
    "cop_x",
    "cop_y",
    "leg_length",
    "theta",
    "semi_axis_x",
    "semi_axis_y",
    "semi_axis_z",
    "angular_momentum_x",
    "angular_momentum_y",
    "angular_momentum_z",
];

const SIZE: (u32, u32) = (1600, 1000);
const COM: RGBColor = RGBColor(31, 119, 180);
const COP: RGBColor = RGBColor(214, 39, 40);
const AXES: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(255, 127, 14), RGBColor(44, 160, 44)];
const LEG: RGBColor = RGBColor(148, 103, 189);
const MOMENTUM: RGBColor = RGBColor(140, 86, 75);

/// What is drawn: times in seconds from the first sample, and the series.
struct Series {
    title: String,
    t: Vec<f64>,
    com: (Vec<f64>, Vec<f64>),
    cop: (Vec<f64>, Vec<f64>),
    leg_length: Vec<f64>,
    tilt: Vec<f64>,
    semi_axes: [Vec<f64>; 3],
    momentum: Vec<f64>,
}

impl Series {
    fn new(r: Reduced, input: &Path) -> Self {
        let t0 = r.stamps.first().copied().unwrap_or(0);
        let t = r.stamps.iter().map(|&s| (s as f64 - t0 as f64) * 1e-9).collect();
        let mut c = r.columns.into_iter();
        let mut next = || c.next().unwrap_or_default();
        let com = (next(), next());
        let cop = (next(), next());
        let leg_length = next();
        // the leg's angle from the vertical: pi/2 - theta (theta its elevation)
        let tilt = next().iter().map(|th| std::f64::consts::FRAC_PI_2 - th).collect();
        let semi_axes = [next(), next(), next()];
        let (kx, ky, kz) = (next(), next(), next());
        let momentum = kx
            .iter()
            .zip(&ky)
            .zip(&kz)
            .map(|((x, y), z)| (x * x + y * y + z * z).sqrt())
            .collect();
        let name = input
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let title = match r.metadata.get("robot").filter(|s| !s.is_empty()) {
            Some(robot) => format!("RMP of {robot}: {name}"),
            None => format!("RMP: {name}"),
        };
        Self {
            title,
            t,
            com,
            cop,
            leg_length,
            tilt,
            semi_axes,
            momentum,
        }
    }
}

/// Runs `plot` from the command line.
pub fn run(args: &PlotArgs) -> Result<Status> {
    let svg = match args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
    {
        Some(e) if e == "svg" => true,
        Some(e) if e == "png" => false,
        _ => bail!("the picture {} must end in .png or .svg", args.output.display()),
    };
    let reduced = read_columns(&args.reduced, &COLUMNS)?;
    let status = match &reduced.damage {
        Some(d) => {
            eprintln!(
                "warning: {}: plotted what was read before the damage: {d}",
                args.reduced.display()
            );
            Status::Truncated
        }
        None => Status::Ok,
    };
    if reduced.stamps.is_empty() {
        bail!("{} has no samples to plot", args.reduced.display());
    }
    let samples = reduced.stamps.len();
    let series = Series::new(reduced, &args.reduced);
    register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| anyhow!("the embedded font does not load"))?;
    let fail = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", args.output.display());
    if svg {
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
            draw(&root, &series).map_err(|e| fail(&e))?;
            root.present().map_err(|e| fail(&e))?;
        }
        write_atomic(&args.output, |f| f.write_all(text.as_bytes()).map_err(Into::into))?;
    } else {
        let mut pixels = vec![0u8; SIZE.0 as usize * SIZE.1 as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
            draw(&root, &series).map_err(|e| fail(&e))?;
            root.present().map_err(|e| fail(&e))?;
        }
        write_atomic(&args.output, |f| write_png(f, &pixels))?;
    }
    if !args.quiet {
        eprintln!("rmp-cli: plotted {samples} samples to {}", args.output.display());
    }
    Ok(status)
}

/// Writes `path` through a temporary file renamed at the end (nothing is
/// left behind on error).
fn write_atomic(path: &Path, write: impl FnOnce(&mut File) -> Result<()>) -> Result<()> {
    let mut out = AtomicFile::create(path)?;
    let mut file = out.take_file()?;
    write(&mut file).with_context(|| format!("cannot write {}", path.display()))?;
    out.commit(file)?;
    Ok(())
}

fn write_png(file: &mut File, rgb: &[u8]) -> Result<()> {
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), SIZE.0, SIZE.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(())
}

type DrawResult<DB> = std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &Series) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let root = root.titled(&s.title, ("sans-serif", 30))?;
    let (track, right) = root.split_horizontally(SIZE.0 * 9 / 20);
    ground_tracks(&track, s)?;
    let panels = right.split_evenly((4, 1));
    let leg = [("r_l", LEG, s.leg_length.as_slice())];
    time_panel(&panels[0], &s.t, "Leg length r_l, CoP to CoM", "leg length (m)", &leg)?;
    let tilt = [("π/2 − θ", LEG, s.tilt.as_slice())];
    time_panel(
        &panels[1],
        &s.t,
        "Leg tilt from the vertical, π/2 − θ",
        "tilt (rad)",
        &tilt,
    )?;
    // along the principal axes, continuous in time (not sorted by size)
    let axes = [
        ("semi_axis_x", AXES[0], s.semi_axes[0].as_slice()),
        ("semi_axis_y", AXES[1], s.semi_axes[1].as_slice()),
        ("semi_axis_z", AXES[2], s.semi_axes[2].as_slice()),
    ];
    time_panel(&panels[2], &s.t, "Equimomental ellipsoid", "semi-axes (m)", &axes)?;
    let k = [("|k_G|", MOMENTUM, s.momentum.as_slice())];
    time_panel(&panels[3], &s.t, "Centroidal angular momentum", "|k_G| (kg m²/s)", &k)?;
    Ok(())
}

/// The range of the finite values of `ys`, padded by 5 % (a unit range
/// around a constant; `-1..1` when there is none).
fn range_of<'a>(ys: impl IntoIterator<Item = &'a f64>) -> Range<f64> {
    let (lo, hi) = ys
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return -1.0..1.0;
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-3)
    };
    (lo - pad)..(hi + pad)
}

/// `r` widened about its centre to `width`, if narrower.
fn widen(r: Range<f64>, width: f64) -> Range<f64> {
    let w = r.end - r.start;
    if w >= width {
        return r;
    }
    let mid = 0.5 * (r.start + r.end);
    (mid - 0.5 * width)..(mid + 0.5 * width)
}

/// The CoM and CoP tracks on the ground, at equal scale along x and y.
fn ground_tracks<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, s: &Series) -> DrawResult<DB> {
    let (label_x, label_y) = (50, 80);
    let mut x = range_of(s.com.0.iter().chain(&s.cop.0));
    let mut y = range_of(s.com.1.iter().chain(&s.cop.1));
    // equal metres per pixel along both axes (the caption is ~40 px)
    let (w, h) = area.dim_in_pixel();
    let (pw, ph) = (
        f64::from(w.saturating_sub(label_y + 20)),
        f64::from(h.saturating_sub(label_x + 60)),
    );
    if pw > 0.0 && ph > 0.0 {
        let scale = ((x.end - x.start) / pw).max((y.end - y.start) / ph);
        x = widen(x, scale * pw);
        y = widen(y, scale * ph);
    }
    let mut chart = ChartBuilder::on(area)
        .caption("Ground tracks", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(label_x)
        .y_label_area_size(label_y)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()?;
    for (name, color, (xs, ys)) in [("CoM", COM, &s.com), ("CoP", COP, &s.cop)] {
        let runs = finite_runs(xs, ys).into_iter().map(|run| thin_track(&run));
        draw_runs(&mut chart, name, color, runs)?;
    }
    draw_legend(&mut chart, 16)
}

/// A chart of two `f64` axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// `runs` as lines of one colour, named once in the legend.
fn draw_runs<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    name: &str,
    color: RGBColor,
    runs: impl IntoIterator<Item = Vec<(f64, f64)>>,
) -> DrawResult<DB> {
    let style = ShapeStyle::from(&color).stroke_width(1);
    let mut first = true;
    for run in runs {
        let drawn = chart.draw_series(LineSeries::new(run, style))?;
        if first {
            drawn
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
            first = false;
        }
    }
    Ok(())
}

/// The legend, top right, in `font_size` px.
fn draw_legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>, font_size: u32) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// One panel of series over time.
fn time_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    t: &[f64],
    caption: &str,
    y_desc: &str,
    lines: &[(&str, RGBColor, &[f64])],
) -> DrawResult<DB> {
    let x = range_of(t.iter());
    let x = t.first().copied().unwrap_or(0.0)..x.end;
    let y = range_of(lines.iter().flat_map(|(_, _, ys)| ys.iter()));
    // headroom above the data for the legend (rows of ~18 px), so it hides no line
    let plot_px = f64::from(area.dim_in_pixel().1.saturating_sub(38 + 16 + 26)).max(1.0);
    let legend = ((18 * lines.len() + 14) as f64 / plot_px).min(0.6);
    let y = y.start..(y.start + (y.end - y.start) / (1.0 - legend));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(80)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("time from the first sample (s)")
        .y_desc(y_desc)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()?;
    for &(name, color, ys) in lines {
        let runs = finite_runs(t, ys).into_iter().map(|run| thin_series(&run));
        draw_runs(&mut chart, name, color, runs)?;
    }
    draw_legend(&mut chart, 13)
}

/// The runs of consecutive points where both coordinates are finite.
fn finite_runs(xs: &[f64], ys: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for (&x, &y) in xs.iter().zip(ys) {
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

/// A time series thinned to about [`MAX_POINTS`]: each bucket gives its
/// minimum and maximum, in time order, so spikes stay visible.
fn thin_series(run: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if run.len() <= MAX_POINTS {
        return run.to_vec();
    }
    let bucket = run.len().div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for chunk in run.chunks(bucket) {
        let lo = chunk.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
        let hi = chunk.iter().enumerate().max_by(|a, b| a.1 .1.total_cmp(&b.1 .1));
        if let (Some((i, &a)), Some((j, &b))) = (lo, hi) {
            if i <= j {
                out.extend([a, b]);
            } else {
                out.extend([b, a]);
            }
        }
    }
    out
}

/// A track thinned to about [`TRACK_POINTS`] by keeping every k-th point (and the last).
fn thin_track(run: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let step = run.len().div_ceil(TRACK_POINTS).max(1);
    let mut out: Vec<(f64, f64)> = run.iter().step_by(step).copied().collect();
    if let Some(&last) = run.last() {
        if out.last() != Some(&last) {
            out.push(last);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_break_at_nan() {
        let xs = [0.0, 1.0, f64::NAN, 3.0, 4.0, 5.0];
        let ys = [0.0, 1.0, 2.0, 3.0, f64::INFINITY, 5.0];
        assert_eq!(
            finite_runs(&xs, &ys),
            vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(3.0, 3.0)], vec![(5.0, 5.0)]]
        );
    }

    /// Thinning keeps the extremes (a one-sample spike survives) and the
    /// time order, and stays within the point budget.
    #[test]
    fn thinning_keeps_spikes() {
        let mut run: Vec<(f64, f64)> = (0..300_000)
            .map(|i| (f64::from(i), (f64::from(i) * 0.01).sin()))
            .collect();
        run[54_321].1 = 7.0;
        run[254_321].1 = -7.0;
        let thin = thin_series(&run);
        assert!(thin.len() <= MAX_POINTS + 2, "{}", thin.len());
        assert!(thin.contains(&(54_321.0, 7.0)) && thin.contains(&(254_321.0, -7.0)));
        assert!(thin.windows(2).all(|w| w[0].0 <= w[1].0));
        let track = thin_track(&run);
        assert!(track.len() <= TRACK_POINTS + 1);
        assert_eq!(track.first(), run.first());
        assert_eq!(track.last(), run.last());
    }

    #[test]
    fn ranges() {
        assert_eq!(range_of([1.0, f64::NAN, 3.0].iter()), 0.9..3.1);
        assert_eq!(range_of([2.0].iter()), 1.0..3.0);
        assert_eq!(range_of([f64::NAN].iter()), -1.0..1.0);
        assert_eq!(widen(0.0..1.0, 3.0), -1.0..2.0);
        assert_eq!(widen(0.0..4.0, 3.0), 0.0..4.0);
    }
}
