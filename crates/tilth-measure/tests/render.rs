//! The renderer against independent references: pixel counts from pixel-centre geometry
//! and from areas, z-buffer order in every view, slabs, colour-map ends, overlays at the
//! pixels they must cover, errors, and a PNG decoded back.

use std::f64::consts::PI;

use tilth_measure::render::{
    Axis, ColourMap, Hit, Picture, Resolution, Scale, Slab, View, HIGHLIGHT_RED, MAX_PIXELS, NO_VALUE,
};
use tilth_measure::MeasureError;

const P: f64 = 0.25e-3;
const EXT: [f64; 4] = [-0.02, 0.02, -0.02, 0.02];

fn picture(view: View) -> Picture {
    let mut p = Picture::new(view);
    p.resolution = Resolution::Pixel(P);
    p.extent = Some(EXT);
    p.axes = false;
    p
}

/// Pixel centres (u, v) of the 160 × 160 grid of `EXT` at `P`, independent of the crate.
fn lattice_count(inside: impl Fn(f64, f64) -> bool) -> u64 {
    let n = 160;
    let mut c = 0;
    for j in 0..n {
        for i in 0..n {
            let (u, v) = (EXT[0] + (i as f64 + 0.5) * P, EXT[2] + (j as f64 + 0.5) * P);
            c += inside(u, v) as u64;
        }
    }
    c
}

#[test]
fn a_sphere_covers_pi_r_squared_in_every_view() {
    let (r, c) = (10e-3, [1.3e-3, -0.7e-3, 4.1e-3]);
    // π r²/p² = 5026.5 pixels; the pixel-centre count of a 40-pixel radius disc is within
    // 0.5 % of it (the lattice error is of order the perimeter, 250 px, times ≈ 0.1 / √perimeter)
    let area = PI * r * r / (P * P);
    for view in [View::Top, View::Side, View::Front] {
        let mut pic = picture(view);
        pic.sphere(c, r, [200, 100, 50]);
        let out = pic.render().unwrap();
        assert_eq!((out.plot.columns, out.plot.rows), (160, 160));
        let n = out.body_pixels(Hit::Sphere(0));
        let [cu, cv, _] = view.project(c);
        let exact = lattice_count(|u, v| (u - cu).powi(2) + (v - cv).powi(2) <= r * r);
        assert_eq!(n, exact, "{view:?}");
        assert!((n as f64 - area).abs() < 0.005 * area, "{view:?}: {n} pixels vs {area:.1}");
    }
}

#[test]
fn a_capsule_along_x_is_a_stadium_from_the_side_and_a_disc_from_the_front() {
    let (r, h) = (3e-3, 8e-3);
    let (p, q) = ([-h, 2e-3, 1e-3], [h, 2e-3, 1e-3]);
    let mut side = picture(View::Side);
    side.capsule(p, q, r, [10, 200, 10]);
    let n = side.render().unwrap().body_pixels(Hit::Capsule(0));
    // stadium: 2r·2h + π r² = 96 + 28.27 mm² = 1989.2 pixels of 0.0625 mm²
    let area = (2.0 * r * 2.0 * h + PI * r * r) / (P * P);
    assert!((n as f64 - area).abs() < 0.01 * area, "side: {n} pixels vs {area:.1}");
    let mut front = picture(View::Front);
    front.capsule(p, q, r, [10, 200, 10]);
    let n = front.render().unwrap().body_pixels(Hit::Capsule(0));
    let exact = lattice_count(|u, v| (u - 2e-3).powi(2) + (v - 1e-3).powi(2) <= r * r);
    assert_eq!(n, exact);
}

#[test]
fn the_body_nearest_the_viewer_wins() {
    // two spheres apart in depth, overlapping in projection: b is higher (top), at lower y
    // (side, looking along +y from −y), further ahead in x (front, looking along −x)
    let a = [0.0, 0.0, 0.0];
    for (view, b) in [
        (View::Top, [2e-3, 2e-3, 12e-3]),
        (View::Side, [2e-3, -12e-3, 2e-3]),
        (View::Front, [12e-3, 2e-3, 2e-3]),
    ] {
        for order in [[a, b], [b, a]] {
            let mut pic = picture(view);
            pic.sphere(order[0], 5e-3, [1, 1, 1]).sphere(order[1], 5e-3, [2, 2, 2]);
            let out = pic.render().unwrap();
            let nearer = if order[0] == b { 0 } else { 1 };
            // the pixel at the midpoint of the two projected centres shows the nearer sphere
            let [ua, va, _] = view.project(a);
            let [ub, vb, _] = view.project(b);
            let (u, v) = (0.5 * (ua + ub), 0.5 * (va + vb));
            let col = ((u - EXT[0]) / P) as usize;
            let row = 159 - ((v - EXT[2]) / P) as usize;
            assert_eq!(out.body_at(col, row), Some(Hit::Sphere(nearer)), "{view:?}");
            // and all of it: its full disc is visible, the farther one loses the lens
            let full = lattice_count(|uu, vv| (uu - ub).powi(2) + (vv - vb).powi(2) <= 25e-6);
            assert_eq!(out.body_pixels(Hit::Sphere(nearer)), full, "{view:?}");
            assert!(out.body_pixels(Hit::Sphere(1 - nearer)) < full);
        }
    }
    // a tool triangle above a sphere hides it in the top view, below it does not
    for (tz, sphere_visible) in [(0.01, false), (-0.01, true)] {
        let mut pic = picture(View::Top);
        pic.sphere([0.0, 0.0, 0.0], 2e-3, [1, 1, 1]);
        pic.triangle([[-0.015, -0.015, tz], [0.015, -0.015, tz], [0.0, 0.015, tz]], [120, 120, 120]);
        let out = pic.render().unwrap();
        assert_eq!(out.body_at(80, 80) == Some(Hit::Sphere(0)), sphere_visible);
        assert!(out.body_pixels(Hit::Triangle(0)) > 0);
    }
}

#[test]
fn a_slab_keeps_exactly_the_bodies_whose_centre_is_inside() {
    let ys = [-3e-3, -1.0001e-3, -1e-3, -0.4e-3, 0.0, 0.9e-3, 1.0002e-3, 2e-3];
    let inside = [false, false, true, true, true, true, false, false];
    let mut pic = picture(View::Side);
    pic.slab = Some(Slab::new(Axis::Y, 0.0, 2e-3));
    for (k, y) in ys.iter().enumerate() {
        pic.sphere([-0.015 + 4e-3 * k as f64, *y, 0.0], 1.5e-3, [9, 9, 9]);
    }
    let out = pic.render().unwrap();
    assert_eq!(out.spheres_drawn, 4);
    for (k, &kept) in inside.iter().enumerate() {
        assert_eq!(out.body_pixels(Hit::Sphere(k)) > 0, kept, "sphere {k} at y = {}", ys[k]);
    }
    // a lateral section seen from the front
    let mut pic = picture(View::Front);
    pic.slab = Some(Slab::new(Axis::X, 5e-3, 1e-3));
    pic.sphere([5.4e-3, 0.0, 0.0], 1e-3, [1, 1, 1]).sphere([5.6e-3, 0.0, 0.0], 1e-3, [1, 1, 1]);
    pic.capsule([4e-3, 5e-3, 0.0], [6e-3, 5e-3, 0.0], 1e-3, [1, 1, 1]);
    let out = pic.render().unwrap();
    assert_eq!((out.spheres_drawn, out.capsules_drawn), (1, 1));
    assert_eq!(out.body_pixels(Hit::Sphere(1)), 0);
}

#[test]
fn colour_maps_end_at_their_stated_colours() {
    assert_eq!(ColourMap::Viridis.at(0.0), [68, 1, 84]);
    assert_eq!(ColourMap::Viridis.at(1.0), [253, 231, 37]);
    assert_eq!(ColourMap::Viridis.at(0.5), [33, 145, 140]);
    assert_eq!(ColourMap::CoolWarm.at(0.0), [59, 76, 192]);
    assert_eq!(ColourMap::CoolWarm.at(0.5), [221, 221, 221]);
    assert_eq!(ColourMap::CoolWarm.at(1.0), [180, 4, 38]);
    let s = Scale::new(ColourMap::Viridis, 2.0, 6.0, "speed", "m/s");
    assert_eq!((s.colour(-1.0), s.colour(2.0)), ([68, 1, 84], [68, 1, 84]));
    assert_eq!((s.colour(6.0), s.colour(60.0)), ([253, 231, 37], [253, 231, 37]));
    assert_eq!(s.colour(f64::NAN), NO_VALUE);
    assert_eq!(s.heading(), "speed (m/s)");
    let d = Scale::diverging(0.0, 5.0, "vertical force", "N");
    assert_eq!((d.lo, d.hi, d.colour(0.0)), (-5.0, 5.0, [221, 221, 221]));
    let f = Scale::fit(ColourMap::Viridis, [3.0, f64::NAN, -1.0, 2.0], "f", "N");
    assert_eq!((f.lo, f.hi), (-1.0, 3.0));
    assert_eq!(Scale::fit(ColourMap::Viridis, [4.0], "f", "N").lo, 3.5);
    // a body facing the viewer keeps its own colour, shading or not: the pixel at the
    // centre of a sphere centred on a pixel centre
    for shading in [0.0, 0.35, 1.0] {
        let mut pic = picture(View::Top);
        pic.shading = shading;
        let c = [EXT[0] + 80.5 * P, EXT[2] + 80.5 * P, 0.0];
        pic.sphere(c, 3e-3, s.colour(6.0));
        let out = pic.render().unwrap();
        assert_eq!(out.plot_rgb(80, 79), [253, 231, 37], "shading {shading}");
        // and darkens towards the rim by the shading: at 0.8 r, facing 0.6
        let rim = out.plot_rgb(80 + 9, 79);
        let f = 1.0 - shading * (1.0 - (1.0f64 - (9.0 * P / 3e-3).powi(2)).sqrt());
        assert_eq!(rim[0], (253.0 * f).round() as u8);
    }
}

#[test]
fn lines_and_markers_cover_the_expected_pixels() {
    let mut pic = picture(View::Top);
    pic.background = [0, 0, 0];
    // a horizontal line 1 px wide between the centres of columns 20 and 119 of row 40
    let y = EXT[2] + (159.0 - 40.0 + 0.5) * P;
    let (xa, xb) = (EXT[0] + 20.5 * P, EXT[0] + 119.5 * P);
    pic.polyline(vec![[xa, y, 0.0], [xb, y, 0.0]], [255, 0, 0]);
    pic.polylines[0].width = 1.0;
    // a marker of radius 3 px centred on the centre of pixel (60, 100): 29 pixel centres
    // within 3 px (the lattice points of a radius-3 disc)
    pic.markers.push(tilth_measure::render::Marker {
        at: [EXT[0] + 60.5 * P, EXT[2] + (159.0 - 100.0 + 0.5) * P, 0.0],
        colour: [0, 255, 0],
        radius: 3.0,
    });
    let out = pic.render().unwrap();
    let (mut red, mut green) = (Vec::new(), 0);
    for row in 0..160 {
        for col in 0..160 {
            match out.plot_rgb(col, row) {
                [255, 0, 0] => red.push((col, row)),
                [0, 255, 0] => green += 1,
                _ => {}
            }
        }
    }
    assert_eq!(red, (20..=119).map(|c| (c, 40)).collect::<Vec<_>>());
    assert_eq!(green, 29);
    // a closed outline of a rectangle: four sides, 2 px wide, clipped to the plot
    let mut pic = picture(View::Side);
    pic.background = [0, 0, 0];
    pic.outline(
        vec![[-0.01, 0.0, -0.01], [0.01, 0.0, -0.01], [0.01, 0.0, 0.01], [-0.01, 0.0, 0.01]],
        [255, 0, 0],
    );
    let out = pic.render().unwrap();
    let n = (0..160)
        .flat_map(|r| (0..160).map(move |c| (c, r)))
        .filter(|&(c, r)| out.plot_rgb(c, r) == [255, 0, 0])
        .count();
    // each side covers the 2 rows (or columns) of centres within 1 px of it, 82 long with caps
    assert!((4 * 2 * 80..=4 * 2 * 82).contains(&n), "{n}");
    assert_eq!(out.plot_rgb(80, 80), [0, 0, 0]);
}

#[test]
fn size_from_a_width_and_the_canvas_around_it() {
    let mut pic = Picture::new(View::Front);
    pic.axes = false;
    pic.resolution = Resolution::Width(400);
    pic.extent = Some([0.0, 0.1, 0.0, 0.05]);
    pic.sphere([0.0, 0.05, 0.02], 0.01, [1, 2, 3]);
    let out = pic.render().unwrap();
    assert_eq!((out.plot.columns, out.plot.rows), (400, 200));
    // nothing with text: a plain 10 px margin and no warning
    assert_eq!((out.width, out.height, out.plot.left, out.plot.top), (420, 220, 10, 10));
    assert!(out.warnings.is_empty());
    // with a title, axes and legend the plot keeps its size and the canvas grows
    pic.title = "front".into();
    pic.axes = true;
    pic.colour_bar = Some(Scale::new(ColourMap::Viridis, 0.0, 1.0, "speed", "m/s"));
    pic.category("high force", HIGHLIGHT_RED);
    let out = pic.render().unwrap();
    assert_eq!((out.plot.columns, out.plot.rows), (400, 200));
    assert!(out.width > 440 && out.height > 220);
    if out.warnings.is_empty() {
        // the font was found: the title row above the plot has dark text pixels
        let dark = (0..out.plot.top - 1).flat_map(|y| (0..out.width).map(move |x| (x, y)));
        assert!(dark.filter(|&(x, y)| out.canvas_rgb(x, y)[0] < 100).count() > 20);
    } else {
        assert!(out.warnings[0].contains("without text"));
    }
    // fitted extent: the bodies with 3 % margins
    pic.extent = None;
    pic.resolution = Resolution::Pixel(1e-3);
    let out = pic.render().unwrap();
    assert_eq!((out.plot.columns, out.plot.rows), (22, 22));
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let bad = |pic: &Picture| match pic.render() {
        Err(MeasureError::Invalid(m)) => m,
        other => panic!("expected an error, got {:?}", other.map(|r| r.width)),
    };
    let mut pic = picture(View::Top);
    pic.extent = Some([0.0, 0.0, 0.0, 1.0]);
    assert!(bad(&pic).contains("empty"));
    pic.extent = Some([0.0, f64::NAN, 0.0, 1.0]);
    assert!(bad(&pic).contains("empty or not finite"));
    let mut pic = picture(View::Top);
    pic.sphere([0.0, f64::INFINITY, 0.0], 1e-3, [0, 0, 0]);
    assert!(bad(&pic).contains("sphere 0"));
    let mut pic = picture(View::Side);
    pic.capsule([0.0; 3], [1e-3, 0.0, 0.0], 0.0, [0, 0, 0]);
    assert!(bad(&pic).contains("capsule 0"));
    let mut pic = picture(View::Top);
    pic.resolution = Resolution::Pixel(1e-7);
    assert!(bad(&pic).contains("too large"));
    pic.resolution = Resolution::Pixel(-1.0);
    assert!(bad(&pic).contains("pixel size"));
    pic.resolution = Resolution::Width(0);
    assert!(bad(&pic).contains("pixel size"));
    let mut pic = Picture::new(View::Top);
    assert!(bad(&pic).contains("nothing to draw"));
    pic.sphere([0.0; 3], 1e-3, [0, 0, 0]);
    pic.slab = Some(Slab::new(Axis::Z, 1.0, 0.01));
    assert!(bad(&pic).contains("nothing to draw"));
    pic.slab = None;
    pic.colour_bar = Some(Scale::new(ColourMap::Viridis, 1.0, 1.0, "speed", "m/s"));
    assert!(bad(&pic).contains("speed"));
    assert!(MAX_PIXELS >= 6800 * 4000);
}

#[test]
fn the_png_decodes_to_the_canvas() {
    let dir = std::env::temp_dir().join(format!("tilth-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("pic.png");
    let mut pic = picture(View::Top);
    pic.sphere([0.0; 3], 5e-3, [200, 10, 10]);
    let out = pic.render().unwrap();
    out.write_png(&path).unwrap();
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = dec.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width as usize, info.height as usize), (out.width, out.height));
    assert_eq!(&buf[..info.buffer_size()], &out.rgb[..]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn legend_values_have_three_significant_digits() {
    use tilth_measure::render::format_value;
    let got: Vec<String> = [0.0, 0.0123, 12.5, 812.4, -3.0, 1.234e-5, 4.567e6].map(format_value).to_vec();
    assert_eq!(got, ["0", "0.0123", "12.5", "812", "-3.00", "1.23e-5", "4.57e6"]);
}
