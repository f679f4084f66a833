//! Geometry of rendered charts, read back with `strutt_plot::layout`: labels never overlap
//! (crowded ones are dropped and reported), a legend outside the plot area covers no data,
//! markers sit at their data coordinates, narrow overlays are thinned or left out, and
//! separate closed curves stay separate paths.

use strutt_plot::{
    Chart, ColorScale, HeatMap, LabelKind, LegendPosition, LineChart, LineStyle, Marker,
    MarkerShape, Polyline, Series, TextLabel, layout, render_svg,
};

fn heat(nx: usize, ny: usize) -> HeatMap {
    let x: Vec<f64> = (0..nx).map(|i| i as f64).collect();
    let y: Vec<f64> = (0..ny).map(|j| j as f64).collect();
    HeatMap {
        title: "crowded".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        z: vec![0.0; nx * ny],
        x,
        y,
        scale: ColorScale::Diverging {
            center: 0.0,
            min: -1.0,
            max: 1.0,
        },
        ..Default::default()
    }
}

fn no_overlaps(l: &strutt_plot::ChartLayout) {
    let boxes: Vec<_> = l.labels.iter().filter_map(|p| p.rect).collect();
    for (i, a) in boxes.iter().enumerate() {
        assert!(
            a.x0 >= l.plot_area.x0 - 1e-9 && a.x1 <= l.plot_area.x1 + 1e-9,
            "label {a:?} leaves the plot area {:?}",
            l.plot_area
        );
        for b in &boxes[i + 1..] {
            assert!(!a.overlaps(b), "labels overlap: {a:?} and {b:?}");
        }
    }
}

/// 40 optional labels crowded into the left tenth of a map (like the tongues n = 5…44 near
/// Ω = 0.05): none of the drawn boxes intersect, every label is either drawn or reported
/// dropped, and the crowding does drop some.
#[test]
fn crowded_optional_labels_never_overlap() {
    let mut hm = heat(200, 50);
    for n in 5..45u32 {
        hm.labels.push(TextLabel {
            x: 2.0 + 40.0 / n as f64,
            y: 45.0,
            text: format!("n={n}"),
            optional: true,
            max_shift: 0,
        });
    }
    let l = &layout(&Chart::Heat(hm), 1200, 800).unwrap()[0];
    let texts: Vec<_> = l
        .labels
        .iter()
        .filter(|p| p.kind == LabelKind::Text)
        .collect();
    assert_eq!(texts.len(), 40, "every label is accounted for");
    no_overlaps(l);
    let dropped = l.dropped();
    assert!(!dropped.is_empty(), "this many cannot all fit");
    assert!(dropped.len() < 40, "some fit");
}

/// A legend to the right of the plot area lies outside it, so it covers no data, and the
/// marker pixel equals the data → pixel map of the layout.
#[test]
fn outside_legend_and_marker_positions() {
    let c = LineChart {
        title: "legend right".into(),
        x_range: Some((0.0, 10.0)),
        y_range: Some((0.0, 5.0)),
        series: vec![Series {
            name: "a line across the whole plot".into(),
            points: vec![(0.0, 0.0), (10.0, 5.0)],
            style: LineStyle::Solid,
            color: None,
        }],
        markers: vec![Marker {
            x: 3.0,
            y: 1.5,
            label: Some("crossing".into()),
            shape: MarkerShape::Circle,
            color: None,
        }],
        legend: LegendPosition::Right,
        ..Default::default()
    };
    let l = &layout(&Chart::Line(c), 1200, 800).unwrap()[0];
    let lg = l.legend.expect("legend drawn");
    assert!(
        lg.x0 >= l.plot_area.x1,
        "legend {lg:?} outside {:?}",
        l.plot_area
    );
    assert!(lg.x1 <= 1200.0);
    let want = l.px((3.0, 1.5));
    let got = l.markers[0];
    // The renderer rounds to whole pixels.
    assert!((got.0 - want.0).abs() <= 0.5 && (got.1 - want.1).abs() <= 0.5);
    no_overlaps(l);
}

/// An overlay 1 data unit wide on a 1000-unit axis (≈ 1 px) is not stroked and is counted
/// in the legend note; one ≈ 5 px wide is stroked thin; a wide one normally.
#[test]
fn narrow_overlays_are_thinned_or_left_out() {
    let mut hm = heat(1000, 10);
    hm.omitted_note = "{n} narrow curves not drawn".into();
    let ring = |x0: f64, w: f64| Polyline {
        points: vec![
            (x0, 1.0),
            (x0 + w, 1.0),
            (x0 + w, 8.0),
            (x0, 8.0),
            (x0, 1.0),
        ],
        style: LineStyle::Solid,
        color: None,
        label: None,
        skip_below_px: 2.0,
        thin_below_px: 10.0,
    };
    hm.overlays = vec![ring(100.0, 1.0), ring(300.0, 5.0), ring(600.0, 200.0)];
    let l = &layout(&Chart::Heat(hm.clone()), 1200, 800).unwrap()[0];
    assert_eq!(l.omitted_overlays, 1);
    assert_eq!(l.thin_overlays, 1);
    let svg = render_svg(&Chart::Heat(hm), 1200, 800).unwrap();
    assert!(svg.contains("1 narrow curves not drawn"));
}

/// Two closed rings one cell apart, in one overlay separated by a break (NaN), are drawn as
/// two closed paths: the SVG holds exactly two polylines of the overlay's colour, each ending
/// where it starts.
#[test]
fn two_islands_stay_two_closed_paths() {
    let mut hm = heat(20, 20);
    let ring = |y0: f64| {
        vec![
            (5.0, y0),
            (9.0, y0),
            (9.0, y0 + 3.0),
            (5.0, y0 + 3.0),
            (5.0, y0),
        ]
    };
    let mut pts = ring(4.0);
    pts.push((f64::NAN, f64::NAN));
    pts.extend(ring(8.0)); // one cell above the first ring's top (y = 7)
    hm.overlays = vec![Polyline {
        points: pts,
        style: LineStyle::Solid,
        color: Some(2),
        label: None,
        ..Default::default()
    }];
    let svg = render_svg(&Chart::Heat(hm), 1200, 800).unwrap();
    // Okabe–Ito palette index 2 (bluish green #009E73).
    let paths: Vec<&str> = svg
        .split("<polyline")
        .skip(1)
        .filter(|p| p.to_ascii_uppercase().contains("#009E73"))
        .collect();
    assert_eq!(paths.len(), 2, "two islands, two paths");
    for p in paths {
        let pts = p
            .split("points=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap();
        let v: Vec<&str> = pts.split_whitespace().collect();
        assert_eq!(v.first(), v.last(), "each island is closed: {pts}");
    }
}
