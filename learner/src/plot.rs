//! PNG line charts (plotters) for learning curves and training metrics: the plots a training run
//! writes ([`crate::train`]), and the figures of `mcaa ppo` and `mcaa experiment`.
//!
//! Every chart keeps its legend off the data, in a column to the right of the plot area, and an
//! axis whose values are all whole numbers (ecological steps, updates) is labelled with whole
//! numbers only.

use crate::error::{BoxedError, Error};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans, shipped with the project (see assets/fonts/DejaVu-LICENSE), so that charts render
/// the same on a machine with no fonts installed.
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            eprintln!("warning: the chart font could not be registered");
        }
    });
}

/// One named series of (x, y) points.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64)>,
}

impl<'a> Series<'a> {
    pub fn new(name: &'a str, points: Vec<(f64, f64)>) -> Self {
        Series { name, points }
    }
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Reference levels (the scripted teams) in greys, apart from the methods' colours.
const LEVEL_COLOURS: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(85, 85, 85),
    RGBColor(140, 140, 140),
    RGBColor(190, 190, 190),
];

/// The plot area's size in pixels; the legend column widens the picture.
const PLOT: (u32, u32) = (900, 540);
const MARGIN: u32 = 16;
const LABEL_FONT: u32 = 14;

/// One row of a legend: a name and how its line is drawn.
struct LegendEntry<'a> {
    name: &'a str,
    colour: RGBColor,
    dashed: bool,
}

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart's ranges, and whether x counts (steps, updates): every x a whole number, then the
/// axis gets whole ticks only.
#[derive(Clone, Copy)]
struct Extent {
    x: (f64, f64),
    y: (f64, f64),
    whole_x: bool,
}

impl Extent {
    /// The box around `points` and the heights `levels` (drawn across the chart), from `floor`
    /// up when one is given, padded by 5 % in y; (0, 1) on an axis with nothing on it.
    fn of(points: impl Iterator<Item = (f64, f64)>, levels: &[f64], floor: Option<f64>) -> Extent {
        let (mut x0, mut x1) = (f64::MAX, f64::MIN);
        let (mut y0, mut y1) = (floor.unwrap_or(f64::MAX), f64::MIN);
        let mut whole_x = true;
        for (x, y) in points {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
            whole_x &= x.fract() == 0.0;
        }
        for &y in levels {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            (x0, x1) = (0.0, 1.0);
        }
        if y0 > y1 {
            (y0, y1) = (0.0, 1.0);
        }
        if x1 - x0 < 1e-9 {
            x1 = x0 + 1.0;
        }
        let pad = ((y1 - y0) * 0.05).max(1e-3);
        Extent {
            x: (x0, x1),
            y: (y0 - pad, y1 + pad),
            whole_x,
        }
    }
}

/// Draws a chart to `path`: the frame, mesh and `legend` by this function, the data by `body`.
/// Drawn under a temporary name, then renamed: a run killed mid-plot leaves no half PNG (the
/// encoder picks the format by extension, so the name keeps .png).
fn draw(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    extent: Extent,
    legend: &[LegendEntry],
    body: impl FnOnce(&mut Chart) -> Result<(), BoxedError>,
) -> Result<(), Error> {
    let Extent {
        x: (x0, x1),
        y: (y0, y1),
        whole_x,
    } = extent;
    register();
    let tmp = path.with_extension("tmp.png");
    let font = ("sans-serif", LABEL_FONT).into_font();
    let run = || -> Result<(), BoxedError> {
        // The legend's column: as wide as its longest name, beside the plot, never on it.
        let legend_width = if legend.is_empty() {
            0
        } else {
            let widest = legend
                .iter()
                .map(|e| {
                    font.box_size(e.name)
                        .map_or(8 * e.name.len() as u32, |(w, _)| w)
                })
                .max()
                .unwrap_or(0);
            widest + 44 + MARGIN
        };
        let root = BitMapBackend::new(&tmp, (PLOT.0 + legend_width, PLOT.1)).into_drawing_area();
        root.fill(&WHITE)?;
        let (plot_area, legend_area) = root.split_horizontally(PLOT.0);
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(title, ("sans-serif", 24))
            .margin(MARGIN)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let integer = |x: &f64| {
            if x.fract().abs() < 1e-9 {
                format!("{x:.0}")
            } else {
                String::new()
            }
        };
        let span = (x1 - x0).round().max(1.0) as usize;
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", LABEL_FONT));
        if whole_x {
            mesh.x_labels((span + 1).min(10))
                .x_label_formatter(&integer);
        }
        mesh.draw()?;
        body(&mut chart)?;
        // The legend's rows from the top of the plot area down.
        let top = chart.plotting_area().get_pixel_range().1.start;
        for (i, e) in legend.iter().enumerate() {
            let y = top + 8 + 22 * i as i32;
            let style = e.colour.stroke_width(2);
            if e.dashed {
                for x in [4, 16] {
                    legend_area.draw(&PathElement::new(vec![(x, y), (x + 8, y)], style))?;
                }
            } else {
                legend_area.draw(&PathElement::new(vec![(4, y), (28, y)], style))?;
            }
            legend_area.draw(&Text::new(
                e.name,
                (36, y - LABEL_FONT as i32 / 2 - 1),
                font.clone(),
            ))?;
        }
        root.present()?;
        Ok(())
    };
    run().map_err(|source| Error::Plot {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::rename(&tmp, path).map_err(|source| Error::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Lines, one per series, with a legend when there are several.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), Error> {
    let extent = Extent::of(
        series.iter().flat_map(|s| s.points.iter().copied()),
        &[],
        None,
    );
    let legend: Vec<LegendEntry> = if series.len() > 1 {
        series
            .iter()
            .enumerate()
            .map(|(i, s)| LegendEntry {
                name: s.name,
                colour: COLOURS[i % COLOURS.len()],
                dashed: false,
            })
            .collect()
    } else {
        Vec::new()
    };
    draw(path, title, (x_label, y_label), extent, &legend, |chart| {
        for (i, s) in series.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            chart.draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))?;
        }
        Ok(())
    })
}

/// One method's curve over seeds: the mean, and the band from the worst to the best seed.
pub struct Band<'a> {
    pub name: &'a str,
    /// (x, mean, low, high), x increasing.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// Curves with their bands, and reference levels drawn as dashed horizontal lines (the
/// scripted teams): the figures of `mcaa experiment`.
pub fn band_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    bands: &[Band],
    levels: &[(&str, f64)],
) -> Result<(), Error> {
    let heights: Vec<f64> = levels.iter().map(|l| l.1).collect();
    let spans = bands.iter().flat_map(|b| b.points.iter());
    // From 0 up: a fitness band is read against zero.
    let extent = Extent::of(
        spans.flat_map(|p| [(p.0, p.2), (p.0, p.3)]),
        &heights,
        Some(0.0),
    );
    let (x0, x1) = extent.x;
    let mut legend: Vec<LegendEntry> = bands
        .iter()
        .enumerate()
        .map(|(i, b)| LegendEntry {
            name: b.name,
            colour: COLOURS[i % COLOURS.len()],
            dashed: false,
        })
        .collect();
    legend.extend(
        levels
            .iter()
            .enumerate()
            .map(|(i, &(name, _))| LegendEntry {
                name,
                colour: LEVEL_COLOURS[i % LEVEL_COLOURS.len()],
                dashed: true,
            }),
    );
    draw(path, title, (x_label, y_label), extent, &legend, |chart| {
        for (i, b) in bands.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            let mut outline: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.3)).collect();
            outline.extend(b.points.iter().rev().map(|p| (p.0, p.2)));
            if outline.len() >= 3 {
                chart.draw_series(std::iter::once(Polygon::new(outline, c.mix(0.18).filled())))?;
            }
            chart.draw_series(LineSeries::new(
                b.points.iter().map(|p| (p.0, p.1)),
                c.stroke_width(2),
            ))?;
        }
        for (i, &(_, y)) in levels.iter().enumerate() {
            let c = LEVEL_COLOURS[i % LEVEL_COLOURS.len()];
            chart.draw_series(DashedLineSeries::new(
                [(x0, y), (x1, y)],
                8,
                5,
                c.stroke_width(2),
            ))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both kinds of chart draw, their legends widening the picture beside the plot area.
    /// `MCAA_KEEP_PLOTS=1` keeps the pictures (in the temporary directory) to look at.
    #[test]
    fn charts_draw_with_their_legends_beside_the_plot() {
        let dir = std::env::temp_dir().join(format!("mcaa-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let steps = |f: fn(f64) -> f64| (1..=12).map(|i| (i as f64, f(i as f64))).collect();
        let line = dir.join("line.png");
        line_chart(
            &line,
            "lines",
            "ecological step",
            "y",
            &[
                Series::new("rising", steps(|x| x)),
                Series::new("a long name for a flat series", steps(|_| 6.0)),
            ],
        )
        .unwrap();
        let band = dir.join("band.png");
        let points = (1..=12)
            .map(|i| (i as f64, i as f64, i as f64 - 1.0, i as f64 + 2.0))
            .collect();
        band_chart(
            &band,
            "bands",
            "ecological step",
            "y",
            &[Band {
                name: "method",
                points,
            }],
            &[("scripted greedy team", 4.0)],
        )
        .unwrap();
        for png in [&line, &band] {
            let bytes = std::fs::read(png).unwrap();
            // The PNG header's width (IHDR, big-endian at byte 16).
            let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
            assert!(width > PLOT.0, "{}: {width} px", png.display());
            assert!(!png.with_extension("tmp.png").exists());
        }
        if std::env::var_os("MCAA_KEEP_PLOTS").is_none() {
            std::fs::remove_dir_all(&dir).ok();
        }
    }
}
