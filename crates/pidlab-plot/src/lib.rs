//! SVG plots of pidlab results, drawn with plotters' SVG backend (no fonts or system
//! libraries needed): heat-map panels for parameter maps and line plots for curves.
#![warn(missing_docs)]

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Plotting or writing failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The plotting backend reported an error.
    #[error("plotting {path}: {message}")]
    Draw {
        /// The file being drawn.
        path: String,
        /// The backend's message.
        message: String,
    },
    /// The data cannot be plotted (empty, non-finite, mismatched sizes).
    #[error("plotting {path}: {message}")]
    Data {
        /// The file being drawn.
        path: String,
        /// What is wrong with the data.
        message: String,
    },
    /// Writing the file failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// One heat-map panel: `values[j * xs.len() + i]` is the value at (`xs[i]`, `ys[j]`). The
/// axes are ticked at the cell centres (the grid's own values).
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Cell centres along x (increasing, positive for log axes).
    pub xs: Vec<f64>,
    /// Cell centres along y.
    pub ys: Vec<f64>,
    /// Values, row by row (y outer, x inner).
    pub values: Vec<f64>,
    /// Text written in each cell, in the order of `values` (empty: none).
    pub labels: Vec<String>,
}

/// A curve of a line plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// Axis labels and scaling shared by the plot functions.
#[derive(Debug, Clone)]
pub struct Axes {
    /// Figure title.
    pub title: String,
    /// x-axis label (with unit).
    pub x_label: String,
    /// y-axis label (with unit).
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn data_err(path: &Path, m: &str) -> Error {
    Error::Data {
        path: path.display().to_string(),
        message: m.to_string(),
    }
}

fn write(path: &Path, svg: String) -> Result<(), Error> {
    std::fs::write(path, svg).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Cell edges around centres: geometric midpoints on a log axis, arithmetic otherwise.
fn edges(c: &[f64], log: bool) -> Vec<f64> {
    let mid = |a: f64, b: f64| if log { (a * b).sqrt() } else { 0.5 * (a + b) };
    let n = c.len();
    if n == 1 {
        return if log {
            vec![c[0] / 1.2, c[0] * 1.2]
        } else {
            vec![c[0] - 0.5, c[0] + 0.5]
        };
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(if log {
        c[0] * c[0] / mid(c[0], c[1])
    } else {
        2.0 * c[0] - mid(c[0], c[1])
    });
    for w in c.windows(2) {
        e.push(mid(w[0], w[1]));
    }
    e.push(if log {
        c[n - 1] * c[n - 1] / mid(c[n - 2], c[n - 1])
    } else {
        2.0 * c[n - 1] - mid(c[n - 2], c[n - 1])
    });
    e
}

/// Formats a number with `digits` significant digits (fixed notation from 1e-3 to 1e6,
/// scientific outside it), for tables and labels.
pub fn sig(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let dec = (digits as i32 - 1 - e).max(0) as usize;
        format!("{v:.dec$}")
    } else {
        format!("{v:.prec$e}", prec = digits.saturating_sub(1))
    }
}

/// A tick label: the shortest of `{}` and three significant digits.
fn short(v: f64) -> String {
    let plain = format!("{v}");
    let sig = format!("{:.3}", v);
    let sig = sig.trim_end_matches('0').trim_end_matches('.').to_string();
    if plain.len() <= sig.len() || v == 0.0 {
        plain
    } else if (v.abs() >= 1e-3 && v.abs() < 1e5) || v == 0.0 {
        sig
    } else {
        format!("{v:.2e}")
    }
}

/// Heat-map panels side by side on one colour scale (shared range of all panels), written as
/// SVG. `axes.log_x/log_y` apply to every panel.
pub fn heatmaps(
    path: &Path,
    axes: &Axes,
    colour_label: &str,
    panels: &[Panel],
) -> Result<(), Error> {
    if panels.is_empty() {
        return Err(data_err(path, "no panels"));
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in panels {
        if p.values.len() != p.xs.len() * p.ys.len() || p.xs.is_empty() || p.ys.is_empty() {
            return Err(data_err(path, "panel values do not match its axes"));
        }
        if !p.labels.is_empty() && p.labels.len() != p.values.len() {
            return Err(data_err(path, "panel labels do not match its values"));
        }
        for v in &p.values {
            if !v.is_finite() {
                return Err(data_err(path, "non-finite value"));
            }
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if hi <= lo {
        hi = lo + 1.0;
    }
    let cols = panels.len().min(5);
    let rows = panels.len().div_ceil(cols);
    let (pw, ph) = (300u32, 300u32);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (pw * cols as u32 + 120, ph * rows as u32 + 40))
                .into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
        let (title_area, body) = root.split_vertically(40);
        title_area
            .titled(&axes.title, ("sans-serif", 18))
            .map_err(|e| draw_err(path, e))?;
        let (grid, bar) = body.split_horizontally(pw * cols as u32);
        let cells = grid.split_evenly((rows, cols));
        for (area, p) in cells.iter().zip(panels) {
            let ex = edges(&p.xs, axes.log_x);
            let ey = edges(&p.ys, axes.log_y);
            let mut b = ChartBuilder::on(area);
            b.caption(&p.title, ("sans-serif", 13))
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(58);
            let (x0, x1) = (ex[0], ex[ex.len() - 1]);
            let (y0, y1) = (ey[0], ey[ey.len() - 1]);
            let rects = p.ys.iter().enumerate().flat_map(|(j, _)| {
                let (ex, ey) = (&ex, &ey);
                p.xs.iter().enumerate().map(move |(i, _)| {
                    let v = p.values[j * p.xs.len() + i];
                    let c = ViridisRGB.get_color_normalized(v as f32, lo as f32, hi as f32);
                    Rectangle::new([(ex[i], ey[j]), (ex[i + 1], ey[j + 1])], c.filled())
                })
            });
            // Each cell's text, white on the dark end of the scale and black on the light end.
            let texts = p.labels.iter().enumerate().map(|(k, t)| {
                let (i, j) = (k % p.xs.len(), k / p.xs.len());
                let u = ((p.values[k] - lo) / (hi - lo)) as f32;
                let colour = if u < 0.55 { WHITE } else { BLACK };
                let style = ("sans-serif", 12)
                    .into_font()
                    .color(&colour)
                    .pos(Pos::new(HPos::Center, VPos::Center));
                Text::new(t.clone(), (p.xs[i], p.ys[j]), style)
            });
            // Ticks at the cell centres (the grid's own values), drawn by hand: plotters'
            // key-point override has no label formatter for f64 axes.
            let mut ticks: Vec<(String, (i32, i32), Pos)> = Vec::new();
            macro_rules! draw {
                ($xr:expr, $yr:expr) => {{
                    let mut ch = b
                        .build_cartesian_2d($xr, $yr)
                        .map_err(|e| draw_err(path, e))?;
                    ch.configure_mesh()
                        .disable_mesh()
                        .x_labels(0)
                        .y_labels(0)
                        .x_desc(&axes.x_label)
                        .y_desc(&axes.y_label)
                        .axis_desc_style(("sans-serif", 13))
                        .draw()
                        .map_err(|e| draw_err(path, e))?;
                    ch.draw_series(rects).map_err(|e| draw_err(path, e))?;
                    ch.draw_series(texts).map_err(|e| draw_err(path, e))?;
                    for &x in &p.xs {
                        let (px, py) = ch.backend_coord(&(x, y0));
                        ticks.push((short(x), (px, py + 6), Pos::new(HPos::Center, VPos::Top)));
                    }
                    for &y in &p.ys {
                        let (px, py) = ch.backend_coord(&(x0, y));
                        ticks.push((short(y), (px - 6, py), Pos::new(HPos::Right, VPos::Center)));
                    }
                }};
            }
            match (axes.log_x, axes.log_y) {
                (true, true) => draw!((x0..x1).log_scale(), (y0..y1).log_scale()),
                (true, false) => draw!((x0..x1).log_scale(), y0..y1),
                (false, true) => draw!(x0..x1, (y0..y1).log_scale()),
                (false, false) => draw!(x0..x1, y0..y1),
            }
            for (t, at, pos) in ticks {
                root.draw(&Text::new(
                    t,
                    at,
                    ("sans-serif", 12).into_font().color(&BLACK).pos(pos),
                ))
                .map_err(|e| draw_err(path, e))?;
            }
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar);
        cb.margin(10)
            .y_label_area_size(60)
            .caption(colour_label, ("sans-serif", 12));
        let mut ch = cb
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(|e| draw_err(path, e))?;
        ch.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(6)
            .y_label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| draw_err(path, e))?;
        let steps = 64;
        ch.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            let c = ViridisRGB.get_color_normalized(a as f32, lo as f32, hi as f32);
            Rectangle::new([(0.0, a), (1.0, b)], c.filled())
        }))
        .map_err(|e| draw_err(path, e))?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    write(path, svg)
}

/// A line plot of one or more series, written as SVG.
pub fn lines(path: &Path, axes: &Axes, series: &[Series]) -> Result<(), Error> {
    let styled: Vec<Styled<'_>> = series
        .iter()
        .enumerate()
        .map(|(k, s)| Styled {
            series: s,
            ci95: None,
            faint: false,
            colour: k,
        })
        .collect();
    draw_lines(path, axes, &styled)
}

/// [`lines`] with a 95 % interval at every point (`ci95[k][i]` the half-width at point i of
/// series k; NaN: no interval there), drawn as error bars.
pub fn lines_with_intervals(
    path: &Path,
    axes: &Axes,
    series: &[Series],
    ci95: &[Vec<f64>],
) -> Result<(), Error> {
    if ci95.len() != series.len()
        || series
            .iter()
            .zip(ci95)
            .any(|(s, c)| s.points.len() != c.len())
    {
        return Err(data_err(path, "intervals do not match the series"));
    }
    let styled: Vec<Styled<'_>> = series
        .iter()
        .zip(ci95)
        .enumerate()
        .map(|(k, (s, c))| Styled {
            series: s,
            ci95: Some(c),
            faint: false,
            colour: k,
        })
        .collect();
    draw_lines(path, axes, &styled)
}

/// Loops (or any curves with their raw data): each `mean[k]` drawn bold over `raw[k]` drawn
/// faint in the same colour (the raw traces carry no legend entry).
pub fn loops(path: &Path, axes: &Axes, mean: &[Series], raw: &[Series]) -> Result<(), Error> {
    if mean.len() != raw.len() {
        return Err(data_err(path, "one raw trace per mean curve"));
    }
    let mut styled: Vec<Styled<'_>> = raw
        .iter()
        .enumerate()
        .map(|(k, s)| Styled {
            series: s,
            ci95: None,
            faint: true,
            colour: k,
        })
        .collect();
    styled.extend(mean.iter().enumerate().map(|(k, s)| Styled {
        series: s,
        ci95: None,
        faint: false,
        colour: k,
    }));
    draw_lines(path, axes, &styled)
}

/// A series with how it is drawn.
struct Styled<'a> {
    series: &'a Series,
    ci95: Option<&'a [f64]>,
    faint: bool,
    colour: usize,
}

fn draw_lines(path: &Path, axes: &Axes, series: &[Styled<'_>]) -> Result<(), Error> {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for st in series {
        for (i, &(x, y)) in st.series.points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite())
                || (axes.log_x && x <= 0.0)
                || (axes.log_y && y <= 0.0)
            {
                continue;
            }
            let h = st
                .ci95
                .map_or(0.0, |c| if c[i].is_finite() { c[i] } else { 0.0 });
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(if axes.log_y { y } else { y - h });
            y1 = y1.max(y + h);
        }
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(data_err(path, "no finite points to plot"));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    if !axes.log_y {
        let pad = 0.05 * (y1 - y0);
        y0 -= pad;
        y1 += pad;
    }
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
        let mut b = ChartBuilder::on(&root);
        b.caption(&axes.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(76);
        macro_rules! draw {
            ($xr:expr, $yr:expr) => {{
                let mut ch = b
                    .build_cartesian_2d($xr, $yr)
                    .map_err(|e| draw_err(path, e))?;
                ch.configure_mesh()
                    .x_desc(&axes.x_label)
                    .y_desc(&axes.y_label)
                    .label_style(("sans-serif", 12))
                    .axis_desc_style(("sans-serif", 14))
                    .draw()
                    .map_err(|e| draw_err(path, e))?;
                for st in series {
                    let c = palette[st.colour % palette.len()];
                    let keep = |&&(x, y): &&(f64, f64)| {
                        x.is_finite()
                            && y.is_finite()
                            && !(axes.log_x && x <= 0.0)
                            && !(axes.log_y && y <= 0.0)
                    };
                    let style = if st.faint {
                        c.mix(0.22).stroke_width(1)
                    } else {
                        c.stroke_width(2)
                    };
                    let drawn = ch
                        .draw_series(LineSeries::new(
                            st.series.points.iter().filter(keep).copied(),
                            style,
                        ))
                        .map_err(|e| draw_err(path, e))?;
                    if !st.faint {
                        drawn.label(st.series.label.clone()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                        });
                    }
                    if let Some(ci) = st.ci95 {
                        ch.draw_series(st.series.points.iter().zip(ci).filter_map(
                            |(&(x, y), &h)| {
                                (x.is_finite() && y.is_finite() && h.is_finite() && h > 0.0).then(
                                    || {
                                        ErrorBar::new_vertical(
                                            x,
                                            if axes.log_y {
                                                y.min(y - h).max(y * 1e-3)
                                            } else {
                                                y - h
                                            },
                                            y,
                                            y + h,
                                            c.stroke_width(1),
                                            8,
                                        )
                                    },
                                )
                            },
                        ))
                        .map_err(|e| draw_err(path, e))?;
                    }
                }
                ch.configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(|e| draw_err(path, e))?;
            }};
        }
        match (axes.log_x, axes.log_y) {
            (true, true) => draw!((x0..x1).log_scale(), (y0..y1).log_scale()),
            (true, false) => draw!((x0..x1).log_scale(), y0..y1),
            (false, true) => draw!(x0..x1, (y0..y1).log_scale()),
            (false, false) => draw!(x0..x1, y0..y1),
        }
        root.present().map_err(|e| draw_err(path, e))?;
    }
    write(path, svg)
}

/// One top view of a cavity: its walls (circles), baffles (rectangles) and particles (discs at
/// their true size), in the cavity's frame. m.
#[derive(Debug, Clone, Default)]
pub struct TopPanel {
    /// Panel title (the time, say).
    pub title: String,
    /// Wall radii.
    pub walls_m: Vec<f64>,
    /// Baffles: four corners each (x, y).
    pub baffles: Vec<[[f64; 2]; 4]>,
    /// Particles: x, y, radius.
    pub particles: Vec<[f64; 3]>,
}

/// Top views side by side (one per instant), written as SVG: the cavity as drawn in Foxglove's
/// 3D panel, seen from above in its own (turning) frame.
pub fn top_views(path: &Path, title: &str, panels: &[TopPanel]) -> Result<(), Error> {
    if panels.is_empty() {
        return Err(data_err(path, "no panels"));
    }
    let reach = panels
        .iter()
        .flat_map(|p| {
            p.walls_m
                .iter()
                .copied()
                .chain(p.particles.iter().map(|q| q[0].hypot(q[1]) + q[2]))
        })
        .fold(0.0_f64, f64::max);
    if !(reach.is_finite() && reach > 0.0) {
        return Err(data_err(path, "nothing to draw"));
    }
    let lim = 1.06 * reach;
    let side = 340u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (side * panels.len() as u32, side + 50))
            .into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
        let (head, body) = root.split_vertically(40);
        head.titled(title, ("sans-serif", 16))
            .map_err(|e| draw_err(path, e))?;
        let cells = body.split_evenly((1, panels.len()));
        for (area, p) in cells.iter().zip(panels) {
            let mut ch = ChartBuilder::on(area)
                .caption(&p.title, ("sans-serif", 13))
                .margin(8)
                .build_cartesian_2d(-lim..lim, -lim..lim)
                .map_err(|e| draw_err(path, e))?;
            let (w, _) = ch.plotting_area().dim_in_pixel();
            let px_per_m = f64::from(w) / (2.0 * lim);
            for &r in &p.walls_m {
                let ring: Vec<(f64, f64)> = (0..=180)
                    .map(|k| {
                        let a = 2.0 * std::f64::consts::PI * f64::from(k) / 180.0;
                        (r * a.cos(), r * a.sin())
                    })
                    .collect();
                ch.draw_series(std::iter::once(PathElement::new(
                    ring,
                    RGBColor(90, 100, 115).stroke_width(2),
                )))
                .map_err(|e| draw_err(path, e))?;
            }
            ch.draw_series(p.baffles.iter().map(|b| {
                Polygon::new(
                    b.iter().map(|c| (c[0], c[1])).collect::<Vec<_>>(),
                    RGBColor(90, 100, 115).mix(0.8).filled(),
                )
            }))
            .map_err(|e| draw_err(path, e))?;
            ch.draw_series(p.particles.iter().map(|q| {
                let r_px = ((q[2] * px_per_m).round() as i32).max(1);
                Circle::new(
                    (q[0], q[1]),
                    r_px,
                    RGBColor(58, 111, 216).mix(0.85).filled(),
                )
            }))
            .map_err(|e| draw_err(path, e))?;
        }
        root.present().map_err(|e| draw_err(path, e))?;
    }
    write(path, svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_svg_files() {
        let dir = std::env::temp_dir().join(format!("pidlab-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let axes = Axes {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            log_x: true,
            log_y: true,
        };
        let xs = vec![0.01, 0.1, 1.0];
        let panel = Panel {
            title: "p".into(),
            xs: xs.clone(),
            ys: xs.clone(),
            values: (0..9).map(f64::from).collect(),
            labels: (0..9).map(|k| format!("v{k}")).collect(),
        };
        heatmaps(&dir.join("h.svg"), &axes, "v", &[panel.clone(), panel]).unwrap();
        let s = std::fs::read_to_string(dir.join("h.svg")).unwrap();
        assert!(s.starts_with("<svg") && s.contains("<rect"));
        // Every cell carries its value, and the axes are ticked at the cell centres.
        for k in 0..9 {
            assert!(s.contains(&format!(">\nv{k}\n<")), "cell label v{k}");
        }
        assert!(
            s.contains(">\n0.01\n<") && s.contains(">\n0.1\n<"),
            "ticks at the centres"
        );
        lines(
            &dir.join("l.svg"),
            &axes,
            &[Series {
                label: "a".into(),
                points: xs.iter().map(|x| (*x, x * x)).collect(),
            }],
        )
        .unwrap();
        assert!(
            std::fs::read_to_string(dir.join("l.svg"))
                .unwrap()
                .contains("<polyline")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
