//! Rendering tests: every chart kind to SVG and PNG, sizes, determinism, atomic saving,
//! NaN handling and input validation.

use std::path::PathBuf;

use strutt_plot::{
    Chart, ColorScale, HeatMap, LegendPosition, LineChart, LineStyle, Marker, MarkerShape, Panels,
    PlotError, Polyline, Scatter, ScatterGroup, Series, TextLabel, VLine, XBand, render_png,
    render_svg, save,
};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1A, b'\n'];

fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], &PNG_SIGNATURE, "PNG signature");
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("PNG header decodes");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG image data decodes");
    (info.width, info.height)
}

fn count(hay: &str, needle: &str) -> usize {
    hay.matches(needle).count()
}

fn line_chart() -> LineChart {
    let stable: Vec<(f64, f64)> = (0..200)
        .map(|i| {
            let om = 0.5 + i as f64 / 100.0;
            (om, 1.0 / ((1.0 - om * om).powi(2) + 0.01).sqrt())
        })
        .collect();
    let mut gappy = stable.clone();
    gappy[50] = (f64::NAN, 1.0);
    gappy[51] = (1.0, f64::INFINITY);
    LineChart {
        title: "FRC Ω sweep, ζ = 0.05, κ = 0.2".into(),
        x_label: "Ω = ω/ω₁".into(),
        y_label: "amplitude a/x_st".into(),
        series: vec![
            Series {
                name: "stable".into(),
                points: stable,
                style: LineStyle::Solid,
                color: None,
            },
            Series {
                name: "unstable".into(),
                points: gappy.iter().map(|&(x, y)| (x, 0.5 * y)).collect(),
                style: LineStyle::Dashed,
                color: Some(1),
            },
            Series {
                name: "dotted".into(),
                points: gappy.iter().map(|&(x, y)| (x, 0.3 * y)).collect(),
                style: LineStyle::Dotted,
                color: None,
            },
            Series {
                name: "RK4".into(),
                points: vec![(1.0, 2.0), (1.5, 1.0), (f64::NAN, 3.0)],
                style: LineStyle::Points(4.0),
                color: None,
            },
        ],
        markers: vec![Marker {
            x: 1.0,
            y: 10.0,
            label: Some("fold μ = +1".into()),
            shape: MarkerShape::Triangle,
            color: None,
        }],
        vlines: vec![VLine {
            x: 1.0,
            label: Some("Ω = 1".into()),
        }],
        bands: vec![XBand {
            x_min: 1.6,
            x_max: 2.0,
            label: Some("operating range".into()),
        }],
        ..Default::default()
    }
}

fn heat_map(nx: usize, ny: usize) -> HeatMap {
    let x: Vec<f64> = (0..nx).map(|i| 0.5 + 2.0 * i as f64 / nx as f64).collect();
    let y: Vec<f64> = (0..ny).map(|j| j as f64 / ny as f64).collect();
    let mut z = Vec::with_capacity(nx * ny);
    for &om in &x {
        for &ka in &y {
            // A smooth tongue around Ω = 2.
            z.push(1.0 + ka - 2.0 * (om - 2.0).abs());
        }
    }
    HeatMap {
        title: "Stability map ζ = 0.02".into(),
        x_label: "Ω".into(),
        y_label: "κ".into(),
        x,
        y,
        z,
        scale: ColorScale::Diverging {
            center: 1.0,
            min: 0.0,
            max: 2.0,
        },
        colorbar_label: "ρ = max|μ|".into(),
        overlays: vec![Polyline {
            points: vec![(1.8, 0.0), (1.9, 0.5), (2.0, 1.0)],
            style: LineStyle::Dashed,
            color: None,
            label: Some("boundary".into()),
            ..Default::default()
        }],
        labels: vec![TextLabel {
            x: 2.0,
            y: 0.8,
            text: "principal tongue".into(),
            ..Default::default()
        }],
        markers: vec![Marker {
            x: 1.2,
            y: 0.3,
            label: Some("design point".into()),
            shape: MarkerShape::Diamond,
            color: Some(4),
        }],
        bands: vec![XBand {
            x_min: 1.0,
            x_max: 1.4,
            label: Some("operating".into()),
        }],
        legend: LegendPosition::Auto,
        x2: None,
        ..Default::default()
    }
}

fn scatter(n: usize) -> Scatter {
    let mut pts = Vec::with_capacity(n);
    let mut v = 0.3f64;
    for i in 0..n {
        let r = 2.8 + 1.2 * (i % 1000) as f64 / 1000.0;
        v = r * v * (1.0 - v);
        pts.push((r, v));
    }
    Scatter {
        title: "Bifurcation diagram η".into(),
        x_label: "Ω".into(),
        y_label: "x(nT)".into(),
        groups: vec![ScatterGroup {
            name: "sweep up".into(),
            points: pts,
            color: None,
        }],
        ..Default::default()
    }
}

fn all_charts() -> Vec<Chart> {
    let mut log = line_chart();
    log.log_y = true;
    log.title = "log-y FRC τ".into();
    vec![
        Chart::Line(line_chart()),
        Chart::Line(log),
        Chart::Heat(heat_map(60, 40)),
        Chart::Scatter(scatter(500)),
        Chart::Scatter(scatter(20_000)),
        Chart::Panels(Panels {
            title: "Ince–Strutt pair".into(),
            columns: 2,
            charts: vec![Chart::Heat(heat_map(40, 30)), Chart::Heat(heat_map(30, 40))],
        }),
    ]
}

#[test]
fn every_kind_renders_to_svg_and_png() {
    for chart in all_charts() {
        let (w, h) = chart.default_size();
        let svg = render_svg(&chart, w, h).expect("svg renders");
        assert!(svg.starts_with("<svg"), "{}", chart.title());
        assert!(svg.trim_end().ends_with("</svg>"), "{}", chart.title());
        assert!(
            svg.contains(chart.title()),
            "title in SVG: {}",
            chart.title()
        );
        let png = render_png(&chart, w, h).expect("png renders");
        assert_eq!(png_size(&png), (w, h));
    }
}

#[test]
fn greek_text_is_kept_in_svg() {
    let svg = render_svg(&Chart::Line(line_chart()), 1200, 800).unwrap();
    for s in ["Ω = ω/ω₁", "ζ = 0.05", "fold μ = +1"] {
        assert!(svg.contains(s), "{s}");
    }
    assert!(svg.contains("font-family=\"DejaVu Sans"));
}

#[test]
fn heat_map_is_one_image_element() {
    let chart = Chart::Heat(heat_map(500, 500));
    let svg = render_svg(&chart, 1200, 800).unwrap();
    assert_eq!(count(&svg, "<image"), 1);
    assert!(svg.contains("data:image/png;base64,"));
    // No per-cell rectangles: the colour bar and labels account for a few hundred at most.
    assert!(count(&svg, "<rect") < 400, "{} rects", count(&svg, "<rect"));
}

#[test]
fn large_heat_map_svg_is_small() {
    let chart = Chart::Heat(heat_map(2000, 2000));
    let svg = render_svg(&chart, 1200, 800).unwrap();
    assert!(svg.len() < 2_000_000, "SVG is {} bytes", svg.len());
    assert_eq!(count(&svg, "<image"), 1);
    let png = render_png(&chart, 1200, 800).unwrap();
    assert_eq!(png_size(&png), (1200, 800));
}

#[test]
fn large_scatter_is_rasterized() {
    let chart = Chart::Scatter(scatter(100_000));
    let svg = render_svg(&chart, 1200, 800).unwrap();
    assert_eq!(count(&svg, "<image"), 1);
    assert!(svg.len() < 1_500_000, "SVG is {} bytes", svg.len());
    let small = render_svg(&Chart::Scatter(scatter(300)), 1200, 800).unwrap();
    assert_eq!(count(&small, "<image"), 0);
}

#[test]
fn output_is_deterministic() {
    for chart in all_charts() {
        let a = render_svg(&chart, 900, 600).unwrap();
        let b = render_svg(&chart, 900, 600).unwrap();
        assert_eq!(a, b, "svg {}", chart.title());
        let a = render_png(&chart, 900, 600).unwrap();
        let b = render_png(&chart, 900, 600).unwrap();
        assert_eq!(a, b, "png {}", chart.title());
    }
}

fn scratch_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt-plot-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn save_writes_both_files_atomically() {
    let dir = scratch_dir("save");
    let stem = dir.join("frc_zeta0.05");
    let chart = Chart::Line(line_chart());
    save(&chart, &stem, 1200, 800).unwrap();
    // Overwriting works too.
    save(&chart, &stem, 1200, 800).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, vec!["frc_zeta0.05.png", "frc_zeta0.05.svg"]);
    let png = std::fs::read(dir.join("frc_zeta0.05.png")).unwrap();
    assert_eq!(png, render_png(&chart, 1200, 800).unwrap());
    let svg = std::fs::read_to_string(dir.join("frc_zeta0.05.svg")).unwrap();
    assert_eq!(svg, render_svg(&chart, 1200, 800).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn failed_render_writes_nothing() {
    let dir = scratch_dir("fail");
    let mut hm = heat_map(10, 10);
    hm.z.pop();
    let err = save(&Chart::Heat(hm), &dir.join("bad"), 1200, 800).unwrap_err();
    assert!(matches!(err, PlotError::InvalidInput(_)), "{err}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn non_finite_values_do_not_panic() {
    let mut hm = heat_map(50, 50);
    for (k, v) in hm.z.iter_mut().enumerate() {
        match k % 7 {
            0 => *v = f64::NAN,
            1 => *v = f64::INFINITY,
            2 => *v = f64::NEG_INFINITY,
            3 => *v = 1e300,
            _ => {}
        }
    }
    hm.overlays[0].points.push((f64::NAN, f64::NAN));
    hm.overlays[0].points.push((1e308, -1e308));
    hm.markers.push(Marker {
        x: f64::NAN,
        y: 0.0,
        label: Some("nan".into()),
        ..Default::default()
    });
    let all_nan = LineChart {
        title: "all NaN".into(),
        series: vec![Series {
            name: "nan".into(),
            points: vec![(f64::NAN, f64::NAN); 10],
            ..Default::default()
        }],
        ..Default::default()
    };
    let mut neg_log = line_chart();
    neg_log.log_y = true;
    neg_log.series[0].points.push((1.0, -5.0));
    neg_log.series[0].points.push((1.1, 0.0));
    let empty = Scatter {
        title: "empty".into(),
        groups: vec![ScatterGroup::default()],
        ..Default::default()
    };
    let flat = LineChart {
        title: "flat".into(),
        series: vec![Series {
            points: vec![(1.0, 3.0), (1.0, 3.0)],
            ..Default::default()
        }],
        ..Default::default()
    };
    for chart in [
        Chart::Heat(hm),
        Chart::Line(all_nan),
        Chart::Line(neg_log),
        Chart::Scatter(empty),
        Chart::Line(flat),
    ] {
        render_svg(&chart, 800, 600).unwrap();
        render_png(&chart, 800, 600).unwrap();
    }
}

#[test]
fn invalid_input_is_rejected() {
    let bad = |c: Chart| matches!(render_svg(&c, 800, 600), Err(PlotError::InvalidInput(_)));
    let mut hm = heat_map(10, 10);
    hm.x[3] = hm.x[2];
    assert!(bad(Chart::Heat(hm)));
    let mut hm = heat_map(10, 10);
    hm.scale = ColorScale::Diverging {
        center: 5.0,
        min: 0.0,
        max: 2.0,
    };
    assert!(bad(Chart::Heat(hm)));
    let mut lc = line_chart();
    lc.x_range = Some((2.0, 1.0));
    assert!(bad(Chart::Line(lc)));
    let mut lc = line_chart();
    lc.log_y = true;
    lc.y_range = Some((0.0, 1.0));
    assert!(bad(Chart::Line(lc)));
    assert!(bad(Chart::Panels(Panels::default())));
    assert!(matches!(
        render_png(&Chart::Line(line_chart()), 10, 600),
        Err(PlotError::BadSize { .. })
    ));
}

#[test]
fn chart_round_trips_through_json() {
    for chart in all_charts() {
        let json = serde_json::to_string(&chart).unwrap();
        let back: Chart = serde_json::from_str(&json).unwrap();
        // NaN breaks `==` and serde_json's float parsing is not bit-exact: compare the
        // structure (same kind, title, number of gaps) and that it renders.
        let again = serde_json::to_string(&back).unwrap();
        assert_eq!(back.title(), chart.title());
        assert_eq!(count(&again, "null"), count(&json, "null"));
        render_svg(&back, 800, 600).unwrap();
    }
    let minimal: Chart =
        serde_json::from_str(r#"{"kind":"line","title":"t","series":[{"points":[[0,1],[1,2]]}]}"#)
            .unwrap();
    render_svg(&minimal, 800, 600).unwrap();
}

#[test]
fn secondary_axis_and_rescaling() {
    // Ω ∈ [0.5, 2.49] drawn in rpm (×1000) with Ω along the top: the rescaled chart holds
    // the same shape in the new units, and the SVG carries both axis labels and the
    // secondary ticks (round Ω values), the primary ticks in rpm.
    let c = line_chart();
    let r = c
        .clone()
        .rescaled(1000.0, 2.0, "pinion speed (rpm)", "DTE (µm)", "Ω secondary");
    assert_eq!(r.series[0].points[10].0, 1000.0 * c.series[0].points[10].0);
    assert_eq!(r.series[0].points[10].1, 2.0 * c.series[0].points[10].1);
    let x2 = r.x2.as_ref().expect("secondary axis");
    assert_eq!(x2.scale, 1e-3);
    let svg = render_svg(&Chart::from(r), 1200, 800).unwrap();
    assert!(svg.contains("pinion speed (rpm)"), "primary label");
    assert!(svg.contains("Ω secondary"), "secondary label");
    let texts: Vec<String> = svg
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').and_then(|(_, r)| r.split_once("</text>")))
        .map(|(t, _)| t.trim().to_string())
        .collect();
    assert!(
        texts.iter().any(|t| t == "1.0"),
        "secondary tick Ω = 1: {texts:?}"
    );
    assert!(texts.iter().any(|t| t == "1000"), "primary tick 1000 rpm");
    // Without a secondary axis nothing changes.
    let plain = render_svg(&Chart::from(c), 1200, 800).unwrap();
    assert!(!plain.contains("Ω secondary"));
}

#[test]
fn heat_map_rescaled_to_rpm_keeps_omega_on_top() {
    // rpm = 1e4 Ω: every x coordinate (cells, overlays, labels, markers, bands) scales by
    // exactly 1e4, the old axis becomes the secondary top axis, and the SVG shows both labels.
    let h = heat_map(40, 30);
    let r = h
        .clone()
        .rescaled_x(1e4, "pinion speed (rpm)", "Ω (old units)");
    for (a, b) in h.x.iter().zip(&r.x) {
        assert_eq!(*b, a * 1e4);
    }
    for (oa, ob) in h.overlays.iter().zip(&r.overlays) {
        for (pa, pb) in oa.points.iter().zip(&ob.points) {
            assert_eq!((pb.0, pb.1), (pa.0 * 1e4, pa.1));
        }
    }
    for (ba, bb) in h.bands.iter().zip(&r.bands) {
        assert_eq!((bb.x_min, bb.x_max), (ba.x_min * 1e4, ba.x_max * 1e4));
    }
    assert!(r.x2.is_some());
    let svg = render_svg(&Chart::Heat(r), 1200, 800).unwrap();
    assert!(svg.contains("pinion speed (rpm)"));
    assert!(svg.contains("Ω (old units)"));
    assert_eq!(count(&svg, "<image"), 1);
}
