//! SVG plots for reports: time against size, and error against time with the Pareto front marked
//! (the cases no other case beats on both time and error), which is how a user picks a method
//! and an iteration count for the error they can accept.

use std::path::Path;

use gpgpu_core::fsutil::{self, Overwrite};
use plotters::prelude::*;

/// One point of an error-against-time plot.
#[derive(Debug, Clone)]
pub struct Point {
    /// Series (method) it belongs to.
    pub series: String,
    /// Label shown beside Pareto points (say "16 it").
    pub label: String,
    /// Time in seconds.
    pub time: f64,
    /// Error (any unit; plotted on a log axis, zeros clamped to the smallest positive value).
    pub error: f64,
}

/// Indices of the Pareto-optimal points: no other point is at least as fast and at least as
/// accurate, and strictly better in one of the two.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    C[i % C.len()]
}

fn log_range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for x in v.filter(|x| *x > 0.0 && x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (1e-9, 1.0);
    }
    if hi <= lo {
        hi = lo * 10.0;
    }
    (lo / 1.5, hi * 1.5)
}

fn err(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// Error (y, log) against time (x, log) per series, Pareto front joined and labelled.
pub fn error_vs_time(
    path: &Path,
    title: &str,
    error_name: &str,
    points: &[Point],
    overwrite: Overwrite,
) -> std::io::Result<()> {
    let (tlo, thi) = log_range(points.iter().map(|p| p.time));
    let (elo, ehi) = log_range(points.iter().map(|p| p.error));
    let clamp = |e: f64| if e > 0.0 { e } else { elo };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((tlo * 1e3..thi * 1e3).log_scale(), (elo..ehi).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (ms)")
            .y_desc(error_name)
            .draw()
            .map_err(err)?;
        let mut names: Vec<&str> = points.iter().map(|p| p.series.as_str()).collect();
        names.dedup();
        let mut seen = Vec::new();
        for n in names {
            if !seen.contains(&n) {
                seen.push(n);
            }
        }
        for (si, name) in seen.iter().enumerate() {
            let c = palette(si);
            let mut pts: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.series == *name)
                .map(|p| (p.time * 1e3, clamp(p.error)))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(1)))
                .map_err(err)?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&(x, y)| Circle::new((x, y), 3, c.filled())))
                .map_err(err)?;
        }
        let te: Vec<(f64, f64)> = points.iter().map(|p| (p.time, p.error)).collect();
        let front = pareto_front(&te);
        let fpts: Vec<(f64, f64)> = front
            .iter()
            .map(|&i| (points[i].time * 1e3, clamp(points[i].error)))
            .collect();
        chart
            .draw_series(LineSeries::new(fpts.clone(), BLACK.stroke_width(2)))
            .map_err(err)?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
        for &i in &front {
            let p = &points[i];
            let at = (p.time * 1e3, clamp(p.error));
            chart
                .draw_series([EmptyElement::at(at)
                    + Circle::new((0, 0), 6, BLACK.stroke_width(2))
                    + Text::new(
                        format!("{} {}", p.series, p.label),
                        (8, -8),
                        ("sans-serif", 11),
                    )])
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    fsutil::write_atomic(path, svg.as_bytes(), overwrite)
}

/// Time (y, log) against size (x, log), one line per series.
pub fn time_vs_size(
    path: &Path,
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
    overwrite: Overwrite,
) -> std::io::Result<()> {
    let (xlo, xhi) = log_range(series.iter().flat_map(|s| s.1.iter().map(|p| p.0)));
    let (ylo, yhi) = log_range(series.iter().flat_map(|s| s.1.iter().map(|p| p.1 * 1e3)));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((xlo..xhi).log_scale(), (ylo..yhi).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("size (elements)")
            .y_desc("time (ms)")
            .draw()
            .map_err(err)?;
        for (i, (name, pts)) in series.iter().enumerate() {
            let c = palette(i);
            let mut pts: Vec<(f64, f64)> = pts
                .iter()
                .map(|&(x, t)| (x, t * 1e3))
                .filter(|p| p.0 > 0.0 && p.1 > 0.0)
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(err)?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    fsutil::write_atomic(path, svg.as_bytes(), overwrite)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        // (time, error)
        let p = [
            (1.0, 10.0),
            (2.0, 5.0),
            (3.0, 6.0),
            (4.0, 1.0),
            (0.5, 20.0),
            (2.0, 5.0),
            (5.0, 1.0),
        ];
        assert_eq!(pareto_front(&p), vec![4, 0, 1, 3]);
        assert!(pareto_front(&[]).is_empty());
        assert_eq!(pareto_front(&[(1.0, f64::NAN), (2.0, 1.0)]), vec![1]);
    }

    #[test]
    fn plots_are_written_as_svg() {
        let dir = std::env::temp_dir().join(format!("gpgpu-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts: Vec<Point> = (1..=4)
            .flat_map(|i| {
                [("a", 1.0), ("b", 0.5)].map(|(s, k)| Point {
                    series: s.into(),
                    label: format!("{i}"),
                    time: i as f64 * 1e-3 * k,
                    error: 1.0 / (i * i) as f64 / k,
                })
            })
            .collect();
        error_vs_time(&dir.join("e.svg"), "t", "err", &pts, Overwrite::Replace).unwrap();
        time_vs_size(
            &dir.join("t.svg"),
            "t",
            &[("gpu".into(), vec![(10.0, 1e-3), (100.0, 2e-3)])],
            Overwrite::Replace,
        )
        .unwrap();
        let s = std::fs::read_to_string(dir.join("e.svg")).unwrap();
        assert!(s.starts_with("<svg") && s.contains("Pareto front"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
