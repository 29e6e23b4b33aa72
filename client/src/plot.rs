//! Pictures with plotters, as SVG or PNG (by the file's extension): the
//! learning curve (validation and test RMSE per epoch), the interest per
//! goal over the workspace (like thesis Fig. 3.3.1) and the goal sets (like
//! Fig. 4.3.1). PNG text uses the bundled font (`client/fonts/`), so no
//! system fonts are needed.

use babble_protocol::goal_flag;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

type R = Result<(), Box<dyn std::error::Error>>;

/// What `--out` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Svg,
    Png,
}

impl Format {
    pub fn of(path: &Path) -> Option<Format> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "svg" => Some(Format::Svg),
            "png" => Some(Format::Png),
            _ => None,
        }
    }
}

const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans-subset.ttf");

fn register_font() -> R {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| "the bundled font does not load".to_string())
    })
    .clone()
    .map_err(Into::into)
}

/// Draws with `f` on a `size` canvas in the format `out`'s extension names.
macro_rules! render {
    ($out:expr, $size:expr, $f:expr) => {{
        register_font()?;
        match Format::of($out).ok_or("name the file *.svg or *.png")? {
            Format::Svg => $f(SVGBackend::new($out, $size).into_drawing_area()),
            Format::Png => $f(BitMapBackend::new($out, $size).into_drawing_area()),
        }
    }};
}

/// `curve`: (epoch, validation RMSE m, test RMSE m) rows.
pub fn curve(out: &Path, curve: &[Vec<f64>]) -> R {
    if curve.is_empty() {
        return Err("no epoch has finished yet: nothing to plot".into());
    }
    render!(out, (800, 480), |root| curve_on(root, curve))
}

fn curve_on<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, curve: &[Vec<f64>]) -> R
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mm = |v: f64| v * 1e3;
    let ymax = curve
        .iter()
        .flat_map(|r| [r[1], r[2]])
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        * 1e3
        * 1.05;
    let (e0, e1) = (
        curve[0][0],
        curve[curve.len() - 1][0].max(curve[0][0] + 1.0),
    );
    let mut chart = ChartBuilder::on(&root)
        .caption("learning curve", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(e0..e1, 0.0..ymax.max(1e-3))?;
    chart
        .configure_mesh()
        .x_desc("epoch")
        .y_desc("RMSE [mm]")
        .draw()?;
    for (k, (name, color)) in [("validation", BLUE), ("test", RED)]
        .into_iter()
        .enumerate()
    {
        let pts: Vec<(f64, f64)> = curve
            .iter()
            .filter(|r| r[k + 1].is_finite())
            .map(|r| (r[0], mm(r[k + 1])))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// `info`: per goal x, y, flags, score, error. `interest`: colour by the
/// selection score; otherwise by goal set.
pub fn goals(out: &Path, info: &[Vec<f64>], interest: bool) -> R {
    if info.is_empty() {
        return Err("the daemon has no goals".into());
    }
    render!(out, (720, 640), |root| goals_on(root, info, interest))
}

fn goals_on<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    info: &[Vec<f64>],
    interest: bool,
) -> R
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (xs, ys): (Vec<f64>, Vec<f64>) = info.iter().map(|g| (g[0], g[1])).unzip();
    let pad = 0.05;
    let (x0, x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min) - pad,
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + pad,
    );
    let (y0, y1) = (
        ys.iter().copied().fold(f64::INFINITY, f64::min) - pad,
        ys.iter().copied().fold(f64::NEG_INFINITY, f64::max) + pad,
    );
    let title = if interest {
        "interest per goal (selection score)"
    } else {
        "goal sets"
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .draw()?;
    if interest {
        let scores: Vec<f64> = info.iter().map(|g| g[3]).collect();
        let (lo, hi) = scores
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let span = if hi > lo { hi - lo } else { 1.0 };
        chart.draw_series(info.iter().map(|g| {
            let t = if g[3].is_finite() {
                (g[3] - lo) / span
            } else {
                0.0
            };
            let c = HSLColor(0.66 * (1.0 - t), 0.9, 0.5);
            Circle::new((g[0], g[1]), 9, c.filled())
        }))?;
        chart.draw_series(info.iter().map(|g| {
            Text::new(
                format!("{:.2}", g[3]),
                (g[0], g[1] + 0.02),
                ("sans-serif", 11),
            )
        }))?;
    } else {
        let sets: [(&str, RGBColor, fn(u32) -> bool); 4] = [
            ("training", GREEN, |f| {
                f & goal_flag::TRAIN != 0 && f & (goal_flag::NOVEL | goal_flag::AUXILIARY) == 0
            }),
            ("auxiliary", BLUE, |f| f & goal_flag::AUXILIARY != 0),
            ("demonstrated", RED, |f| {
                f & goal_flag::DEMO != 0 && f & goal_flag::NOVEL == 0
            }),
            ("novel", BLACK, |f| f & goal_flag::NOVEL != 0),
        ];
        for (name, color, pick) in sets {
            let pts: Vec<(f64, f64)> = info
                .iter()
                .filter(|g| pick(g[2] as u32))
                .map(|g| (g[0], g[1]))
                .collect();
            chart
                .draw_series(
                    pts.into_iter()
                        .map(move |p| Circle::new(p, 7, color.filled())),
                )?
                .label(name)
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
