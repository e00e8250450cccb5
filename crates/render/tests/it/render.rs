//! Whole-frame tests against analytic expectations.

use render::state::{Frame, FrameSink, RenderConfig, Renderer, RiError};

#[derive(Default)]
struct Collect {
    frames: Vec<Frame>,
    errors: Vec<String>,
}

impl FrameSink for Collect {
    fn frame(&mut self, frame: Frame) {
        self.frames.push(frame);
    }
    fn error(&mut self, e: &RiError) {
        self.errors.push(e.to_string());
    }
}

fn render_with(rib: &str, config: RenderConfig) -> Collect {
    let mut c = Collect::default();
    let mut r = Renderer::new(&mut c, config);
    r.read_bytes(rib.as_bytes(), "t.rib").expect("in-memory read");
    c
}

fn render(rib: &str) -> Collect {
    render_with(rib, RenderConfig::default())
}

/// The mean of channel `c` over the frame.
fn mean(frame: &Frame, c: usize) -> f64 {
    let fb = &frame.image;
    let n = fb.width * fb.height;
    (0..n).map(|i| fb.rgba[i * 4 + c] as f64).sum::<f64>() / n as f64
}

const HEADER: &str = r#"Format 200 200 1
ScreenWindow -1 1 -1 1
Projection "orthographic"
PixelSamples 4 4
PixelFilter "box" 1 1
Display "mem" "framebuffer" "rgba"
"#;

#[test]
fn disk_coverage_matches_its_area() {
    let rib = format!("{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0.1 -0.05 0\nDisk 5 0.5 360\nWorldEnd\n");
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let expected = std::f64::consts::PI * 0.25 / 4.0;
    let got = mean(&c.frames[0], 3);
    assert!((got - expected).abs() / expected < 0.005, "coverage {got} vs {expected}");
}

#[test]
fn sphere_coverage_matches_its_disk() {
    let rib = format!("{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\nSphere 0.6 -0.6 0.6 360\nWorldEnd\n");
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let expected = std::f64::consts::PI * 0.36 / 4.0;
    let got = mean(&c.frames[0], 3);
    assert!((got - expected).abs() / expected < 0.005, "coverage {got} vs {expected}");
}

#[test]
fn lambertian_sphere_follows_the_cosine_law() {
    // A distant light along the view direction: brightness = N . L = -nz.
    let f = lit_sphere(0.25, "Translate 0 0 5\n", 0.9);
    let (worst, _) = cosine_law_errors(&f, (0.0, 0.0), 0.9);
    assert!(worst < 0.01, "largest deviation from the cosine law: {worst}");
}

/// A matte sphere of `radius` placed by `place`, at ShadingRate `rate`,
/// lit by a distant light from the eye.
fn lit_sphere(rate: f32, place: &str, radius: f32) -> Frame {
    let rib = format!(
        "{HEADER}WorldBegin\nLightSource \"distantlight\" 1 \"from\" [0 0 0] \"to\" [0 0 1] \"intensity\" 1\n\
         Surface \"matte\" \"Ka\" 0 \"Kd\" 1\nShadingRate {rate}\n{place}Sphere {radius} {} {radius} 360\nWorldEnd\n",
        -radius
    );
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    c.frames.into_iter().next().expect("a frame")
}

/// The largest and the mean deviation of a frame's red channel from the
/// cosine law `sqrt(1 - r^2)` of a sphere of radius `radius` about
/// `centre` (orthographic, the HEADER's screen, lit from the eye), over
/// the pixels within r^2 <= 0.8 of it.
fn cosine_law_errors(f: &Frame, (cx, cy): (f64, f64), radius: f64) -> (f64, f64) {
    let fb = &f.image;
    let (mut worst, mut sum, mut n): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for py in 0..fb.height {
        for px in 0..fb.width {
            let x = ((px as f64 + 0.5) / 100.0 - 1.0 - cx) / radius;
            let y = (1.0 - (py as f64 + 0.5) / 100.0 - cy) / radius;
            let r2 = x * x + y * y;
            if r2 > 0.8 {
                continue;
            }
            let got = fb.rgba[(py * fb.width + px) * 4] as f64;
            let e = (got - (1.0 - r2).sqrt()).abs();
            (worst, sum, n) = (worst.max(e), sum + e, n + 1.0);
        }
    }
    (worst, sum / n)
}

#[test]
fn transparent_layers_composite_per_channel() {
    for (n, o) in [(1usize, 0.5f32), (10, 0.1), (200, 0.02)] {
        let mut rib = format!("{HEADER}WorldBegin\nSurface \"constant\"\nOpacity {o} {o} {o}\n");
        for i in 0..n {
            rib.push_str(&format!("Disk {z} 3 360\n", z = 2.0 + i as f32 * 0.01));
        }
        rib.push_str("WorldEnd\n");
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let expected = 1.0 - (1.0 - o as f64).powi(n as i32);
        let a = mean(&c.frames[0], 3);
        let r = mean(&c.frames[0], 0);
        assert!((a - expected).abs() < 1e-4, "{n} layers of {o}: alpha {a}, expected {expected}");
        assert!((r - expected).abs() < 1e-4, "{n} layers of {o}: red {r}, expected {expected}");
    }
}

#[test]
fn matte_objects_cut_holes_in_what_lies_behind() {
    // A red plane behind a matte disk of radius 0.5: where the disk is
    // opaque the pixels are black with alpha 0 (the disk is a holdout), so
    // the mean alpha is 1 less the disk's share of the frame. A matte of
    // opacity o lets through 1 - o of the plane, and adds nothing itself.
    for o in [1.0f64, 0.5] {
        let rib = format!(
            "{HEADER}WorldBegin\nSurface \"constant\"\nColor 1 0 0\n\
             Polygon \"P\" [-1 -1 5  1 -1 5  1 1 5  -1 1 5]\n\
             AttributeBegin\nMatte 1\nColor 0 1 0\nOpacity {o} {o} {o}\nTranslate 0.1 -0.05 0\nDisk 2 0.5 360\nAttributeEnd\nWorldEnd\n"
        );
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let share = std::f64::consts::PI * 0.25 / 4.0;
        let expected = 1.0 - o * share;
        let (a, r, g) = (mean(&c.frames[0], 3), mean(&c.frames[0], 0), mean(&c.frames[0], 1));
        assert!((a - expected).abs() / expected < 0.005, "matte of opacity {o}: alpha {a}, expected {expected}");
        assert!((r - expected).abs() / expected < 0.005, "matte of opacity {o}: red {r}, expected {expected}");
        assert!(g.abs() < 1e-6, "a matte object adds no colour: green {g}");
    }
}

#[test]
fn smooth_shading_interpolates_vertex_colours_linearly() {
    // A square whose red runs from 0 at x = -1 to 1 at x = 1 ("Cs" per
    // vertex), coarsely diced (ShadingRate 64: micropolygons of 8 pixels):
    // smooth interpolation gives every pixel the red at its centre, flat
    // ("constant") one value per micropolygon, off by up to half of one.
    let fb_red = |interp: &str| {
        let rib = format!(
            "{HEADER}WorldBegin\nSurface \"constant\"\nShadingRate 64\nShadingInterpolation \"{interp}\"\n\
             Polygon \"P\" [-1 -1 5  1 -1 5  1 1 5  -1 1 5] \"Cs\" [0 0 0  1 0 0  1 0 0  0 0 0]\nWorldEnd\n"
        );
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let fb = &c.frames[0].image;
        let mut worst = 0.0f64;
        for y in 0..fb.height {
            for x in 4..fb.width - 4 {
                let want = (x as f64 + 0.5) / fb.width as f64;
                worst = worst.max((fb.rgba[(y * fb.width + x) * 4] as f64 - want).abs());
            }
        }
        worst
    };
    let (smooth, flat) = (fb_red("smooth"), fb_red("constant"));
    // (Samples are jittered within the pixel: the box filter's mean of a
    // linear ramp is the value at the samples' mean position.)
    assert!(smooth < 0.002, "smooth: largest error {smooth}");
    assert!(flat > 0.01, "flat: largest error {flat}, no more than smooth's");
}

#[test]
fn layers_composite_per_channel_at_any_sample_count() {
    // 1, 9 (a partly used lane group) and 81 samples per pixel (two groups
    // of 64): each channel composites its own opacity, alpha their mean.
    let o = [0.1f64, 0.2, 0.3];
    let n = 12;
    for xs in [1, 3, 9] {
        let header = HEADER.replace("Format 200 200 1", "Format 48 48 1").replace("PixelSamples 4 4", &format!("PixelSamples {xs} {xs}"));
        let mut rib = format!("{header}WorldBegin\nSurface \"constant\"\nOpacity {} {} {}\n", o[0], o[1], o[2]);
        for i in 0..n {
            rib.push_str(&format!("Disk {z} 3 360\n", z = 2.0 + i as f32 * 0.01));
        }
        rib.push_str("WorldEnd\n");
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let want: Vec<f64> = o.iter().map(|o| 1.0 - (1.0 - o).powi(n)).collect();
        for (ch, w) in want.iter().enumerate() {
            let got = mean(&c.frames[0], ch);
            assert!((got - w).abs() < 1e-4, "{xs}x{xs} samples, channel {ch}: {got}, expected {w}");
        }
        let alpha = mean(&c.frames[0], 3);
        let w = want.iter().sum::<f64>() / 3.0;
        assert!((alpha - w).abs() < 1e-4, "{xs}x{xs} samples, alpha {alpha}, expected {w}");
    }
}

#[test]
fn a_grid_leaves_one_point_per_pixel_per_layer() {
    // A disk of one-pixel micropolygons over the whole frame: each touches
    // about four pixels, and those that share a pixel merge into one
    // visible point; the composite is still exact.
    let header = HEADER.replace("Format 200 200 1", "Format 64 64 1");
    let rib = format!("{header}WorldBegin\nSurface \"constant\"\nOpacity 0.3 0.3 0.3\nDisk 2 3 360\nWorldEnd\n");
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let f = &c.frames[0];
    let mp = f.stats.micropolygons.load(std::sync::atomic::Ordering::Relaxed);
    let points = f.stats.visible_points.load(std::sync::atomic::Ordering::Relaxed);
    assert!(mp > 64 * 64, "{mp} micropolygons");
    // Four 32x32 buckets, each sampling a one-pixel margin: 4 * 34 * 34
    // pixels, plus the pixels along seams between the disk's grids (which
    // hold a point of each). Unmerged, every micropolygon would leave a
    // point in each of the ~4 pixels it touches.
    let region = 4 * 34 * 34;
    assert!(points >= region as u64 && points as f64 <= 1.2 * region as f64, "{points} points from {mp} micropolygons");
    // (Within 1e-4: where the disk's pieces meet, grids diced at different
    // rates leave hairline cracks that a few of the 65536 samples fall in.)
    for ch in [0, 3] {
        assert!((mean(f, ch) - 0.3).abs() < 1e-4, "channel {ch}: {}", mean(f, ch));
    }
}

#[test]
fn both_sides_of_a_transparent_sphere_composite() {
    // Seen through, a sphere of opacity o is two layers where its disk is:
    // the front and back halves of one grid never merge into one point.
    let rib = format!("{HEADER}WorldBegin\nSurface \"constant\"\nOpacity 0.4 0.4 0.4\nTranslate 0 0 5\nSphere 0.6 -0.6 0.6 360\nWorldEnd\n");
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let fb = &c.frames[0].image;
    let two = 1.0 - 0.6f32 * 0.6;
    // Pixels well inside the disk (radius 60 pixels around the centre).
    for (x, y) in [(100usize, 100usize), (70, 100), (100, 140), (130, 120)] {
        let a = fb.rgba[(y * fb.width + x) * 4 + 3];
        assert!((a - two).abs() < 1e-4, "alpha at ({x}, {y}): {a}, expected {two}");
    }
    // Its coverage-weighted mean: two layers over the disk's area.
    let expected = std::f64::consts::PI * 0.36 / 4.0 * f64::from(two);
    let got = mean(&c.frames[0], 3);
    assert!((got - expected).abs() / expected < 0.005, "mean alpha {got} vs {expected}");
}

#[test]
fn a_closed_surface_is_covered_across_its_seams() {
    // A transparent torus seen along its axis is two layers over its
    // annulus (radii 0.35 and 0.85: 35 and 85 pixels). Diced as one grid
    // (one bucket, a large grid size), the grid meets itself along the
    // seams where u and v wrap around (u = 0 runs along the rotated x
    // axis): the pixels there are inside the grid's outline, covered by
    // the micropolygons on both sides, counted once. (Split into pieces
    // diced at different rates, the pieces' shared edges are different
    // polylines, and a few samples between them are covered twice or not
    // at all.)
    let o = 0.4f32;
    let two = 1.0 - (1.0 - o) * (1.0 - o);
    let header = HEADER.replace("Display", "Option \"limits\" \"bucketsize\" [200 200] \"gridsize\" [1000000]\nDisplay");
    for angle in [0.0f32, 33.0] {
        let rib = format!("{header}WorldBegin\nSurface \"constant\"\nOpacity {o} {o} {o}\nTranslate 0 0 5\nRotate {angle} 0 0 1\nTorus 0.6 0.25 0 360 360\nWorldEnd\n");
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let fb = &c.frames[0].image;
        let (sin, cos) = angle.to_radians().sin_cos();
        // Pixels along the seam (both sides of it) and across the ring.
        for k in 0..40 {
            let d = 0.42 + 0.01 * k as f32;
            for (x, y) in [(d * cos, d * sin), (-d * sin, d * cos), (-d * cos, -d * sin)] {
                let (px, py) = (((x + 1.0) * 100.0) as usize, ((1.0 - y) * 100.0) as usize);
                let a = fb.rgba[(py * fb.width + px) * 4 + 3];
                assert!((a - two).abs() < 1e-4, "angle {angle}: alpha at ({px}, {py}) {a}, expected {two}");
            }
        }
        let expected = 4.0 * std::f64::consts::PI * 0.6 * 0.25 / 4.0 * f64::from(two);
        let got = mean(&c.frames[0], 3);
        assert!((got - expected).abs() / expected < 0.005, "angle {angle}: mean alpha {got} vs {expected}");
    }
}

/// Renders a red square of opacity `op`, tilted in depth from `z0` (at
/// x = -1) to `z1` (at x = 1), among faint blue squares of opacity `od`
/// facing the camera at depths `layers` (written in that order), the square
/// one grid in one bucket; checks every third pixel of each column against
/// the analytic red (1 - od)^m op, m the layers in front of the square's
/// depth at the column's centre, and skips the columns with a layer within
/// `ambiguous` of that depth (the square's depth varies across a pixel).
/// Gives the pixels checked.
fn tilted_square_among_layers(layers: &[f64], (od, op): (f64, f64), (z0, z1): (f64, f64), ambiguous: f64) -> usize {
    let header = HEADER
        .replace("Format 200 200 1", "Format 100 100 1")
        .replace("Display", "Option \"limits\" \"bucketsize\" [100 100] \"gridsize\" [100000]\nDisplay");
    let mut rib = format!("{header}WorldBegin\nSurface \"constant\"\nColor 0 0 1\nOpacity {od} {od} {od}\n");
    for z in layers {
        rib.push_str(&format!("Polygon \"P\" [-2 -2 {z}  2 -2 {z}  2 2 {z}  -2 2 {z}]\n"));
    }
    rib.push_str(&format!("Color 1 0 0\nOpacity {op} {op} {op}\nPolygon \"P\" [-1 -1 {z0}  1 -1 {z1}  1 1 {z1}  -1 1 {z0}]\nWorldEnd\n"));
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let fb = &c.frames[0].image;
    let mut checked = 0;
    for px in 0..100 {
        let zp = z0 + (z1 - z0) * (px as f64 + 0.5) / 100.0;
        if layers.iter().any(|z| (z - zp).abs() < ambiguous) {
            continue;
        }
        let m = layers.iter().filter(|&&z| z < zp).count();
        let want = (1.0 - od).powi(m as i32) * op;
        for py in (0..100).step_by(3) {
            let got = f64::from(fb.rgba[(py * fb.width + px) * 4]);
            assert!((got - want).abs() < 1e-4, "pixel ({px}, {py}): red {got}, expected {want} ({m} layers in front)");
            checked += 1;
        }
    }
    checked
}

#[test]
fn a_steep_layer_composites_in_depth_order_among_many() {
    // A transparent red square tilted in depth (z = 5 + 1.5 x) among 150
    // faint blue squares facing the camera, one every 0.05 in depth. The
    // tilted square is one grid (one bucket, a large grid size: no seams
    // between grids), sampled when the queue reaches its nearest corner;
    // its 10000 points wait in some 600 depth bins, which are composited
    // one by one as the queue's front passes them, between the layers: the
    // points must still be composited after the layers in front of them
    // and before those behind. Where m layers are in front of it, its red
    // is (1 - 0.01)^m 0.3; across a pixel its depth varies by 0.03. (Seams
    // between grids of a surface this steep: see
    // `a_steep_surface_split_into_grids_is_one_layer_across_its_seams`.)
    let layers: Vec<f64> = (0..150).map(|i| 2.013 + 0.05 * i as f64).collect();
    let checked = tilted_square_among_layers(&layers, (0.01, 0.3), (3.5, 6.5), 0.016);
    assert!(checked > 500, "{checked} pixels checked");
}

#[test]
fn points_within_one_depth_bin_composite_in_depth_order() {
    // The same as above, within a depth range of 0.003: a bucket's points
    // wait in bins 2^-10 of their depth wide (0.005 at depth 5), so that
    // the tilted square's points and the ten layers' all share a bin or
    // two. The square is sampled first (its nearest corner is nearest);
    // its points that lie behind a layer arrive before that layer's, and
    // the bin's sort must still put them after. A bin of some 40000
    // points spans many chunks of the store, too. Across a pixel the
    // square's depth varies by 3e-5.
    let layers: Vec<f64> = (0..10).rev().map(|i| 5.00065 + 0.0003 * i as f64).collect();
    let checked = tilted_square_among_layers(&layers, (0.05, 0.3), (5.0005, 5.0035), 2e-5);
    assert!(checked > 2500, "{checked} pixels checked");
}

#[test]
fn a_layer_covering_part_of_a_pixel_keeps_its_place_among_whole_ones() {
    // Three layers of opacity 0.5: red over the whole frame at depth 5,
    // green left of x = 0.005 at depth 6 (its edge halves pixel column
    // 100), blue over the whole frame at depth 7. A pixel's points that
    // cover all its samples composite as one run (not sample by sample);
    // green's point in column 100 covers only some samples and must end
    // red's run first, and blue must come after it. Left of the edge green
    // is 0.25 and blue 0.125, right of it 0 and 0.25; in column 100, where
    // a fraction f of the samples is green (green = 0.25 f), blue is
    // 0.25 - 0.125 f. Compositing green before red's run would give green
    // 0.5 f and the blue of a wrong f.
    let rib = format!(
        "{HEADER}WorldBegin\nSurface \"constant\"\nOpacity 0.5 0.5 0.5\n\
         Color 1 0 0\nPolygon \"P\" [-2 -2 5  2 -2 5  2 2 5  -2 2 5]\n\
         Color 0 1 0\nPolygon \"P\" [-2 -2 6  0.005 -2 6  0.005 2 6  -2 2 6]\n\
         Color 0 0 1\nPolygon \"P\" [-2 -2 7  2 -2 7  2 2 7  -2 2 7]\nWorldEnd\n"
    );
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let f = &c.frames[0];
    for y in (0..200).step_by(7) {
        for x in [0, 50, 99, 101, 150, 199] {
            let [r, g, b, _] = px(f, x, y);
            let want = if x < 100 { [0.5, 0.25, 0.125] } else { [0.5, 0.0, 0.25] };
            for (got, want) in [r, g, b].into_iter().zip(want) {
                assert!((got - want).abs() < 1e-5, "pixel ({x}, {y}): {:?}, expected {want:?}", [r, g, b]);
            }
        }
        let [r, g, b, _] = px(f, 100, y);
        let frac = 4.0 * g;
        assert!((0.2..0.8).contains(&frac), "pixel (100, {y}): green {g}");
        assert!((r - 0.5).abs() < 1e-5 && (b - (0.25 - 0.125 * frac)).abs() < 1e-5, "pixel (100, {y}): {:?}", [r, g, b]);
    }
}

#[test]
fn a_steep_surface_split_into_grids_is_one_layer_across_its_seams() {
    // A transparent square tilted in depth (z = 5 + 3 x) diced into many
    // small grids (gridsize 16). A sample on the edge two grids share is
    // covered by a micropolygon of each; the two points, valued at their
    // own micropolygons' centroids, are up to a micropolygon's depth
    // range apart, and must still count once: every pixel inside the
    // square is one layer, red = alpha = o. (Counted twice, a seam sample
    // would be o + (1 - o) o.)
    let o = 0.3f64;
    let header = HEADER
        .replace("Format 200 200 1", "Format 100 100 1")
        .replace("Display", "Option \"limits\" \"gridsize\" [16]\nDisplay");
    let rib = format!(
        "{header}WorldBegin\nSurface \"constant\"\nColor 1 0 0\nOpacity {o} {o} {o}\nPolygon \"P\" [-1.5 -1.5 0.5  1.5 -1.5 9.5  1.5 1.5 9.5  -1.5 1.5 0.5]\nWorldEnd\n"
    );
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let f = &c.frames[0];
    let grids = f.stats.grids.load(std::sync::atomic::Ordering::Relaxed);
    assert!(grids > 50, "{grids} grids");
    let fb = &f.image;
    let mut worst = 0.0f64;
    for py in 0..100 {
        for px in 0..100 {
            for ch in [0, 3] {
                let got = f64::from(fb.rgba[(py * fb.width + px) * 4 + ch]);
                worst = worst.max((got - o).abs());
            }
        }
    }
    assert!(worst < 1e-4, "worst pixel off by {worst}");
}

#[test]
fn small_spheres_cover_their_disks() {
    // Spheres of 0.7 to 6 pixels' radius (the seed's stars are about one):
    // diced by size alone they would be a few flat facets covering as
    // little as 63% of their disk. 49 of each at scattered sub-pixel
    // offsets; their summed coverage is 49 pi r^2, opaque, and a sphere
    // of opacity o seen through is two layers: 1 - (1 - o)^2.
    for (r_px, o) in [(0.7f32, 1.0f32), (1.0, 1.0), (2.0, 0.5), (3.0, 1.0), (6.0, 1.0)] {
        let mut rib = format!("{HEADER}WorldBegin\nSurface \"constant\"\nOpacity {o} {o} {o}\n");
        rib = rib.replace("PixelSamples 4 4", "PixelSamples 8 8");
        for k in 0..49 {
            let (x, y) = (-0.84 + 0.28 * (k % 7) as f32 + 0.000_37 * k as f32, -0.84 + 0.28 * (k / 7) as f32 + 0.000_61 * k as f32);
            let r = r_px / 100.0;
            rib.push_str(&format!("AttributeBegin\nTranslate {x} {y} 5\nSphere {r} {} {r} 360\nAttributeEnd\n", -r));
        }
        rib.push_str("WorldEnd\n");
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let f = &c.frames[0];
        let got = mean(f, 3) * (200.0 * 200.0);
        let layers = 1.0 - (1.0 - f64::from(o)).powi(2);
        let expected = 49.0 * std::f64::consts::PI * f64::from(r_px * r_px) * layers;
        assert!((got - expected).abs() / expected < 0.015, "radius {r_px} px, opacity {o}: coverage {got:.2} vs {expected:.2}");
    }
    // One-sided, right way out or inside out, a sphere is one layer.
    for radius in [0.01f32, -0.01] {
        let mut rib = format!("{HEADER}WorldBegin\nSides 1\nSurface \"constant\"\nOpacity 0.5 0.5 0.5\n").replace("PixelSamples 4 4", "PixelSamples 8 8");
        for k in 0..49 {
            let (x, y) = (-0.84 + 0.28 * (k % 7) as f32 + 0.000_37 * k as f32, -0.84 + 0.28 * (k / 7) as f32 + 0.000_61 * k as f32);
            rib.push_str(&format!("AttributeBegin\nTranslate {x} {y} 5\nSphere {radius} -0.01 0.01 360\nAttributeEnd\n"));
        }
        rib.push_str("WorldEnd\n");
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let got = mean(&c.frames[0], 3) * (200.0 * 200.0);
        let expected = 49.0 * std::f64::consts::PI * 0.5;
        assert!((got - expected).abs() / expected < 0.015, "one-sided, radius {radius}: coverage {got:.2} vs {expected:.2}");
    }
}

#[test]
fn layers_behind_an_opaque_enough_stack_are_culled() {
    // Faint layers (0.98 transmission each) in front of a red disk: the
    // stack is opaque to `othreshold` (0.996) after 274 layers, so each
    // sample composites that many and everything behind is culled, as it
    // arrives or before it is shaded, instead of being kept and sorted:
    // 1500 layers cost what 300 do. The pixels are the analytic composite.
    let header = HEADER.replace("Format 200 200 1", "Format 32 32 1");
    let stack = |n: usize| {
        let mut rib = format!("{header}WorldBegin\nSurface \"constant\"\nOpacity 0.02 0.02 0.02\n");
        for i in 0..n {
            rib.push_str(&format!("Disk {z} 3 360\n", z = 2.0 + i as f32 * 0.001));
        }
        rib.push_str("Color 1 0 0\nOpacity 1 1 1\nDisk 4 3 360\nWorldEnd\n");
        let mut c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        c.frames.remove(0)
    };
    let k = (0.004f64.ln() / 0.98f64.ln()).ceil() as i32; // layers to reach othreshold
    let expected = 1.0 - 0.98f64.powi(k);
    let (few, many) = (stack(300), stack(1500));
    for ch in [0, 1, 3] {
        let got = mean(&many, ch);
        assert!((got - expected).abs() < 1e-4, "channel {ch}: {got}, expected {expected}");
    }
    let points = |f: &Frame| f.stats.visible_points.load(std::sync::atomic::Ordering::Relaxed);
    // A pixel's samples are found done when its list is flushed, every 64
    // new points: the 1500-layer stack makes at most 64 layers more than
    // the k that reach the threshold (all 300 of the other make points).
    let bound = points(&few) as f64 * (k as f64 + 64.0) / 300.0;
    assert!(points(&many) as f64 <= bound, "{} visible points for 1500 layers, {} for 300", points(&many), points(&few));
    assert!(many.stats.occlusion_culled.load(std::sync::atomic::Ordering::Relaxed) > 0);
}

/// A visible point is stored per 32 samples of its pixel: at 9, 36 and 81
/// samples a pixel (one slot; two; three, over two groups of 64) a stack
/// of coloured layers composites to its analytic colour where they cover
/// the pixel, and a semi-transparent disk in front covers its analytic
/// area.
#[test]
fn layers_composite_alike_at_any_number_of_samples() {
    let layers = [(2.0f32, [1.0f32, 0.0, 0.0]), (2.1, [0.0, 1.0, 0.0]), (2.2, [0.0, 0.0, 1.0]), (2.3, [1.0, 1.0, 1.0])];
    let o = 0.3f32;
    // Front to back over black: colour sum of t o c, t the transmittance
    // in front.
    let mut expected = [0.0f64; 4];
    let mut t = 1.0f64;
    for (_, c) in layers {
        for k in 0..3 {
            expected[k] += t * f64::from(o) * f64::from(c[k]);
        }
        expected[3] += t * f64::from(o);
        t *= 1.0 - f64::from(o);
    }
    for n in [3, 6, 9] {
        let header = HEADER.replace("PixelSamples 4 4", &format!("PixelSamples {n} {n}")).replace("Format 200 200 1", "Format 64 64 1");
        let mut rib = format!("{header}WorldBegin\nSurface \"constant\"\nOpacity {o} {o} {o}\n");
        for (z, c) in layers {
            rib.push_str(&format!("Color {} {} {}\nPolygon \"P\" [-1.2 -1.2 {z} 1.2 -1.2 {z} 1.2 1.2 {z} -1.2 1.2 {z}]\n", c[0], c[1], c[2]));
        }
        let c = render(&format!("{rib}WorldEnd\n"));
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let fb = &c.frames[0].image;
        for (i, px) in fb.rgba.chunks_exact(4).enumerate() {
            for k in 0..4 {
                assert!((f64::from(px[k]) - expected[k]).abs() < 1e-5, "{n}x{n} samples, pixel {i} channel {k}: {} vs {}", px[k], expected[k]);
            }
        }
        // A disk of opacity 0.5 in front of the stack: its area takes half
        // of what lies behind.
        let disk = "AttributeBegin\nOpacity 0.5 0.5 0.5\nColor 0 0 0\nTranslate 0.1 -0.05 1\nDisk 0 0.5 360\nAttributeEnd\n";
        let c = render(&format!("{rib}{disk}WorldEnd\n"));
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        let fraction = std::f64::consts::PI * 0.25 / 4.0;
        let alpha = expected[3] + fraction * 0.5 * (1.0 - expected[3]);
        let got = mean(&c.frames[0], 3);
        assert!((got - alpha).abs() / alpha < 0.005, "{n}x{n} samples: alpha {got} vs {alpha}");
        let red = expected[0] * (1.0 - 0.5 * fraction);
        let got = mean(&c.frames[0], 0);
        assert!((got - red).abs() / red < 0.005, "{n}x{n} samples: red {got} vs {red}");
    }
}

#[test]
fn layers_hide_what_lies_behind_them_before_they_are_composited() {
    // Faint tilted squares (one grid each), each reaching from depth 2 to
    // 2.2 across the frame, 0.0002 apart: while the queue takes them, in
    // the order of their nearest depths, the points of most pixels wait
    // uncomposited (a pixel 0.1 deep holds 500 squares' points before the
    // first of them is final). The layers' product still bounds every
    // sample's transmittance, and once it is below `othreshold`'s limit
    // (after 274 layers) the squares behind make no points there: 1200
    // squares make no more points than 600. The pixels are the analytic
    // composite.
    let header = HEADER.replace("Format 200 200 1", "Format 32 32 1");
    let stack = |n: usize| {
        let mut rib = format!("{header}WorldBegin\nSurface \"constant\"\nShadingRate 9\nOpacity 0.02 0.02 0.02\n");
        for i in 0..n {
            let z = 2.0 + i as f32 * 0.0002;
            rib.push_str(&format!("Polygon \"P\" [-1.2 -1.2 {z} 1.2 -1.2 {} 1.2 1.2 {} -1.2 1.2 {z}]\n", z + 0.2, z + 0.2));
        }
        rib.push_str("WorldEnd\n");
        let mut c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        c.frames.remove(0)
    };
    let k = (0.004f64.ln() / 0.98f64.ln()).ceil() as i32;
    let expected = 1.0 - 0.98f64.powi(k);
    let (few, many) = (stack(600), stack(1200));
    for f in [&few, &many] {
        for ch in [0, 3] {
            let got = mean(f, ch);
            assert!((got - expected).abs() < 1e-4, "channel {ch}: {got}, expected {expected}");
        }
    }
    let points = |f: &Frame| f.stats.visible_points.load(std::sync::atomic::Ordering::Relaxed);
    assert!(points(&many) <= points(&few), "{} visible points for 1200 layers, {} for 600", points(&many), points(&few));
}

#[test]
fn crop_windows_tile_the_image_exactly() {
    let scene = "WorldBegin\nLightSource \"distantlight\" 1\nSurface \"plastic\"\nTranslate 0.2 0 5\nSphere 0.7 -0.7 0.7 360\nWorldEnd\n";
    let base = HEADER.replace("PixelFilter \"box\" 1 1", "PixelFilter \"gaussian\" 2 2");
    let full = render(&format!("{base}{scene}"));
    let f = &full.frames[0].image;
    let mut assembled = vec![0.0f32; f.rgba.len()];
    for (x0, x1, y0, y1) in [(0.0, 0.37, 0.0, 0.5), (0.37, 1.0, 0.0, 0.5), (0.0, 0.61, 0.5, 1.0), (0.61, 1.0, 0.5, 1.0)] {
        let c = render(&format!("{base}CropWindow {x0} {x1} {y0} {y1}\n{scene}"));
        let t = &c.frames[0].image;
        for row in 0..t.height {
            for col in 0..t.width {
                let (gx, gy) = (t.origin.0 + col, t.origin.1 + row);
                for k in 0..4 {
                    assembled[(gy * f.width + gx) * 4 + k] = t.rgba[(row * t.width + col) * 4 + k];
                }
            }
        }
    }
    assert!(assembled == f.rgba, "crop tiles differ from the full image");
}

#[test]
fn threads_do_not_change_the_pixels() {
    let mut rib = format!("{HEADER}WorldBegin\nSurface \"constant\"\nOpacity 0.3 0.3 0.3\n");
    for i in 0..40 {
        let a = i as f32 * 0.37;
        rib.push_str(&format!("AttributeBegin\nTranslate {} {} {}\nSphere 0.3 -0.3 0.3 360\nAttributeEnd\n", a.sin() * 0.6, a.cos() * 0.6, 3.0 + i as f32 * 0.05));
    }
    rib.push_str("WorldEnd\n");
    let one = render_with(&rib, RenderConfig { threads: 1, ..Default::default() });
    let two = render_with(&rib, RenderConfig { threads: 2, ..Default::default() });
    assert!(one.frames[0].image.rgba == two.frames[0].image.rgba);
    let again = render_with(&rib, RenderConfig { threads: 2, ..Default::default() });
    assert!(again.frames[0].image.rgba == two.frames[0].image.rgba);
    // Shaders with noise, derivatives, lights and displacement too.
    let shaded = rib
        .replace("Surface \"constant\"", "LightSource \"pointlight\" 1 \"intensity\" [3]\nSurface \"star_surface\"\n\
                  Attribute \"displacementbound\" \"sphere\" [0.1]\nDisplacement \"star_prominence_disp\"");
    let one = render_with(&shaded, RenderConfig { threads: 1, ..Default::default() });
    let two = render_with(&shaded, RenderConfig { threads: 2, ..Default::default() });
    assert!(one.errors.is_empty(), "{:?}", one.errors);
    assert!(one.frames[0].image.rgba == two.frames[0].image.rgba);
    assert!(mean(&one.frames[0], 0) > 0.01);
}

#[test]
fn errors_are_reported_and_the_frame_still_renders() {
    let rib = format!(
        "{HEADER}WorldBegin\nSurface \"constant\"\nSphere 1 -1 1 360 \"varying color Cs\" [1 0 0]\nAttributeEnd\n\
         ReadArchive \"no-such-archive.rib\"\nTranslate 0 0 5\nDisk 0 0.5 360\nWorldEnd\n"
    );
    let c = render(&rib);
    assert_eq!(c.frames.len(), 1);
    assert_eq!(c.errors.len(), 3, "{:#?}", c.errors);
    assert!(c.errors[0].starts_with("t.rib:9:1: error: Sphere: primitive variable \"Cs\" (varying color): expected 12 values, found 3"), "{}", c.errors[0]);
    assert!(c.errors[1].contains("AttributeEnd"), "{}", c.errors[1]);
    assert!(c.errors[2].contains("cannot find archive \"no-such-archive.rib\""), "{}", c.errors[2]);
    let expected = std::f64::consts::PI * 0.25 / 4.0;
    assert!((mean(&c.frames[0], 3) - expected).abs() / expected < 0.01);
}

#[test]
fn motion_blocks_use_the_first_sample() {
    let moving = format!("{HEADER}WorldBegin\nSurface \"constant\"\nMotionBegin [0 1]\nTranslate 0.5 0 5\nTranslate -0.5 0 5\nMotionEnd\nDisk 0 0.3 360\nWorldEnd\n");
    let still = format!("{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0.5 0 5\nDisk 0 0.3 360\nWorldEnd\n");
    let (a, b) = (render(&moving), render(&still));
    assert!(a.errors.is_empty(), "{:?}", a.errors);
    assert!(a.frames[0].image.rgba == b.frames[0].image.rgba);
}

#[test]
fn a_cancelled_render_delivers_no_frame() {
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    let rib = format!("{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\nDisk 0 0.5 360\nWorldEnd\n");
    let cancel = Arc::new(AtomicBool::new(true));
    let c = render_with(&rib, RenderConfig { cancel: Some(cancel), ..Default::default() });
    assert!(c.frames.is_empty());
    assert!(c.errors.is_empty(), "{:?}", c.errors);
}

/// A fresh directory for a test's archive files.
fn archive_dir(test: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("lichtspiel-delayed-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn archive_counts(frame: &Frame) -> (u64, u64) {
    use std::sync::atomic::Ordering::Relaxed;
    (frame.stats.archives_expanded.load(Relaxed), frame.stats.archives_freed.load(Relaxed))
}

const DELAYED_HEADER: &str = r#"Format 160 120 1
ScreenWindow -1.333 1.333 -1 1
Projection "perspective" "fov" 60
PixelSamples 3 3
PixelFilter "gaussian" 2 2
Option "limits" "bucketsize" [16 16]
Display "mem" "framebuffer" "rgba"
"#;

#[test]
fn a_delayed_archive_off_screen_is_never_opened() {
    let off = format!(
        "{HEADER}WorldBegin\nProcedural \"DelayedReadArchive\" [\"no-such-delayed.rib\"] [5 6 5 6 1 2]\n\
         Procedural \"DelayedReadArchive\" [\"no-such-delayed.rib\"] [-1 1 -1 1 -3 -2]\nWorldEnd\n"
    );
    let c = render(&off);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    assert_eq!(archive_counts(&c.frames[0]), (0, 0));
    let on = format!("{HEADER}WorldBegin\nProcedural \"DelayedReadArchive\" [\"no-such-delayed.rib\"] [-0.5 0.5 -0.5 0.5 1 2]\nWorldEnd\n");
    let c = render(&on);
    assert_eq!(c.errors.len(), 1, "{:?}", c.errors);
    assert!(c.errors[0].starts_with("t.rib:8:1: error: Procedural:"), "{}", c.errors[0]);
    assert!(c.errors[0].contains("cannot find archive \"no-such-delayed.rib\""), "{}", c.errors[0]);
    // Read once (by its first bucket), though the bound reaches many.
    assert_eq!(archive_counts(&c.frames[0]), (1, 1));
}

/// A scene whose geometry is either inline or in delayed archives, read
/// with the state of the Procedural call (transform, color, surface,
/// lights, coordinate systems).
fn delayed_scene(dir: &std::path::Path, delayed: bool) -> String {
    let a = "CoordSysTransform \"pivot\"\nTranslate -0.4 0.1 0\nSphere 0.5 -0.5 0.5 360\nColor 0.2 0.9 0.3\nTranslate 0.9 -0.2 0.5\nSphere 0.45 -0.45 0.45 300\n";
    let b = "Opacity 0.5 0.5 0.5\nRotate 30 0 0 1\nDisk 0.3 0.8 360\nAttributeBegin\nSurface \"constant\"\nTranslate 0 0 -0.5\nPatch \"bilinear\" \"P\" [-0.3 -0.3 0 0.3 -0.3 0 -0.3 0.3 0 0.3 0.3 0]\nAttributeEnd\n";
    // Off screen, so never read.
    let never = if delayed { "Procedural \"DelayedReadArchive\" [\"never-read.rib\"] [20 21 20 21 5 6]\n" } else { "" };
    let (ia, ib) = if delayed {
        std::fs::write(dir.join("a.rib"), a).expect("write a.rib");
        std::fs::write(dir.join("b.rib"), b).expect("write b.rib");
        (
            format!("Procedural \"DelayedReadArchive\" [\"{}\"] [-2.5 2.5 -2 2 3.5 8]\n", dir.join("a.rib").display()),
            format!("Procedural \"DelayedReadArchive\" [\"{}\"] [-1 1 -1 1 -1 1]\n", dir.join("b.rib").display()),
        )
    } else {
        (a.to_string(), b.to_string())
    };
    format!(
        "{DELAYED_HEADER}WorldBegin\nLightSource \"ambientlight\" 1 \"intensity\" 0.2\nLightSource \"distantlight\" 2 \"from\" [1 1 -1] \"to\" [0 0 0]\n\
         TransformBegin\nTranslate 0.2 0 6\nCoordinateSystem \"pivot\"\nTransformEnd\n\
         Surface \"plastic\"\nAttributeBegin\nColor 0.9 0.4 0.1\n{ia}AttributeEnd\n\
         AttributeBegin\nIlluminate 2 0\nColor 0.3 0.3 1\nTranslate -1 -0.8 4\n{ib}AttributeEnd\n\
         {never}Translate 0 0 9\nPolygon \"P\" [-4 -3 0 4 -3 0 4 3 0 -4 3 0]\nWorldEnd\n"
    )
}

#[test]
fn a_delayed_archive_renders_as_its_geometry_inline() {
    let dir = archive_dir("inline");
    let inline = delayed_scene(&dir, false);
    let delayed = delayed_scene(&dir, true);
    let want = render_with(&inline, RenderConfig { threads: 1, ..Default::default() });
    assert!(want.errors.is_empty(), "{:?}", want.errors);
    for threads in [1, 2] {
        let got = render_with(&delayed, RenderConfig { threads, ..Default::default() });
        assert!(got.errors.is_empty(), "{:?}", got.errors);
        let (w, g) = (&want.frames[0].image, &got.frames[0].image);
        assert!(w.rgba == g.rgba, "{threads} threads: pixels differ from the inline scene");
        assert!(w.z == g.z, "{threads} threads: depths differ from the inline scene");
        assert_eq!(archive_counts(&got.frames[0]), (2, 2), "expanded and freed");
    }
    // The archives' geometry was drawn at all.
    let bare = render(&delayed.replace("a.rib", "empty.rib").replace("b.rib", "empty.rib").replace("never-read.rib", "empty.rib"));
    assert!(bare.errors.len() == 2 && bare.frames[0].image.rgba != want.frames[0].image.rgba, "{:?}", bare.errors);
    assert!(mean(&want.frames[0], 3) > 0.2, "{}", mean(&want.frames[0], 3));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn delayed_archives_nest_and_report_their_errors_in_order() {
    let dir = archive_dir("nested");
    // outer.rib names inner.rib relative to its own directory.
    let outer_body = "Sphere 0.6 -0.6 0.6 360\nTranslate 0.8 0 0\n";
    let inner_body = "Color 0 1 0\nDisk 0 0.4 360\n";
    std::fs::write(
        dir.join("outer.rib"),
        format!("{outer_body}Procedural \"DelayedReadArchive\" [\"inner.rib\"] [-0.5 0.5 -0.5 0.5 -0.5 0.5]\nSphere 1 2 3\nFrobnicate\n"),
    )
    .expect("write outer.rib");
    std::fs::write(dir.join("inner.rib"), format!("{inner_body}Procedural \"DelayedReadArchive\" [\"missing.rib\"] [-0.1 0.1 -0.1 0.1 0 0.1]\nIlluminate 99 1\n"))
        .expect("write inner.rib");
    let outer = dir.join("outer.rib");
    let head = "WorldBegin\nSurface \"constant\"\nTranslate -0.5 0 5\n";
    let delayed = format!("{DELAYED_HEADER}{head}Procedural \"DelayedReadArchive\" [\"{}\"] [-1 2 -1 1 -1 1]\nWorldEnd\n", outer.display());
    let inline = format!("{DELAYED_HEADER}{head}{outer_body}{inner_body}WorldEnd\n");
    let want = render(&inline);
    assert!(want.errors.is_empty(), "{:?}", want.errors);
    let mut first: Option<Vec<String>> = None;
    for threads in [1, 2, 2] {
        let got = render_with(&delayed, RenderConfig { threads, ..Default::default() });
        assert!(want.frames[0].image.rgba == got.frames[0].image.rgba, "{threads} threads: pixels differ");
        // The missing innermost archive is read (and fails) too.
        assert_eq!(archive_counts(&got.frames[0]), (3, 3));
        match &first {
            None => first = Some(got.errors.clone()),
            Some(f) => assert_eq!(f, &got.errors, "{threads} threads: errors differ"),
        }
    }
    let errors = first.expect("rendered");
    assert_eq!(errors.len(), 4, "{errors:#?}");
    // The outer archive's errors, then the inner one's, then the innermost.
    assert!(errors[0].contains("outer.rib:4:1: error: Sphere"), "{}", errors[0]);
    assert!(errors[1].contains("outer.rib:5:1: error:"), "{}", errors[1]);
    assert!(errors[2].contains("inner.rib:4:1: error: Illuminate"), "{}", errors[2]);
    assert!(errors[3].contains("inner.rib:3:1: error: Procedural: cannot find archive \"missing.rib\""), "{}", errors[3]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn objects_keep_the_attributes_set_inside_them() {
    let rib = format!(
        "{HEADER}WorldBegin\nSurface \"constant\"\n\
         ObjectBegin 1\nDisk 5 0.2 360\nObjectEnd\n\
         ObjectBegin 2\nAttributeBegin\nColor [0 0 1]\nDisk 5 0.2 360\nAttributeEnd\nObjectEnd\n\
         Color [1 0 0]\nAttributeBegin\nTranslate -0.5 0 0\nObjectInstance 1\nAttributeEnd\n\
         AttributeBegin\nTranslate 0.5 0 0\nObjectInstance 2\nAttributeEnd\n\
         ObjectBegin 3\nOpacity [0.5 0.5 0.5]\nDisk 5 0.2 360\nObjectEnd\n\
         AttributeBegin\nColor [0 1 0]\nTranslate 0 0.5 0\nObjectInstance 3\nAttributeEnd\nWorldEnd\n"
    );
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let fb = &c.frames[0].image;
    let px = |x: usize, y: usize| &fb.rgba[(y * fb.width + x) * 4..(y * fb.width + x) * 4 + 4];
    // Object 1 takes the instance's red; object 2 keeps its own blue.
    assert_eq!(px(50, 100), &[1.0, 0.0, 0.0, 1.0]);
    assert_eq!(px(150, 100), &[0.0, 0.0, 1.0, 1.0]);
    // Object 3 keeps only what it changed (opacity) and takes the
    // instance's green.
    assert_eq!(px(100, 50), &[0.0, 0.5, 0.0, 0.5]);
}

#[test]
fn declarations_are_shared_with_archives() {
    let dir = std::env::temp_dir().join(format!("lichtspiel-decl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    // The header declares a name the main file uses; the main file declares
    // one the body archive uses.
    std::fs::write(dir.join("header.rib"), "Declare \"glowcolor\" \"uniform color\"\n").expect("write");
    std::fs::write(dir.join("body.rib"), "Surface \"glow\" \"starsize\" [2]\nDisk 5 0.5 360\n").expect("write");
    // A shader found next to the RIB file, with the parameters used.
    std::fs::write(dir.join("glow.sl"), "surface glow(color glowcolor = 0; float starsize = 1;) { Oi = Os; Ci = Os * Cs; }")
        .expect("write");
    let main = format!(
        "ReadArchive \"header.rib\"\n{HEADER}WorldBegin\nDeclare \"starsize\" \"uniform float\"\n\
         Surface \"glow\" \"glowcolor\" [1 0 0]\nReadArchive \"body.rib\"\nWorldEnd\n"
    );
    std::fs::write(dir.join("main.rib"), main).expect("write");
    let mut c = Collect::default();
    let mut r = Renderer::new(&mut c, RenderConfig::default());
    r.read_file(&dir.join("main.rib")).expect("read");
    std::fs::remove_dir_all(&dir).ok();
    assert!(c.errors.is_empty(), "{:#?}", c.errors);
    assert_eq!(c.frames.len(), 1);
    let expected = std::f64::consts::PI * 0.25 / 4.0;
    assert!((mean(&c.frames[0], 3) - expected).abs() / expected < 0.01);
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("lichtspiel-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn px(frame: &Frame, x: usize, y: usize) -> [f32; 4] {
    let fb = &frame.image;
    let i = (y * fb.width + x) * 4;
    [fb.rgba[i], fb.rgba[i + 1], fb.rgba[i + 2], fb.rgba[i + 3]]
}

/// Writes an 8-bit PNG of `w` x `h` pixels (`data` row by row, top first).
fn write_png(path: &std::path::Path, w: u32, h: u32, color: png::ColorType, data: &[u8]) {
    let f = std::fs::File::create(path).expect("create");
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w, h);
    enc.set_color(color);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().expect("header").write_image_data(data).expect("data");
}

#[test]
fn painted_plastic_shows_its_texture() {
    let dir = temp_dir("tex");
    // 2x2 PNG: red, green / blue, white (top row first).
    write_png(&dir.join("map.png"), 2, 2, png::ColorType::Rgb, &[255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255]);
    let rib = format!(
        "{HEADER}Option \"searchpath\" \"texture\" [\"{}\"]\nWorldBegin\nLightSource \"ambientlight\" 1\n\
         Surface \"paintedplastic\" \"Ka\" 1 \"Kd\" 0 \"Ks\" 0 \"texturename\" \"map.png\"\n\
         Patch \"bilinear\" \"P\" [-1 1 1  1 1 1  -1 -1 1  1 -1 1]\nWorldEnd\n",
        dir.display()
    );
    let c = render(&rib);
    std::fs::remove_dir_all(&dir).ok();
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let f = &c.frames[0];
    let near = |a: [f32; 4], b: [f32; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 0.02);
    assert!(near(px(f, 50, 50), [1.0, 0.0, 0.0]), "{:?}", px(f, 50, 50));
    assert!(near(px(f, 150, 50), [0.0, 1.0, 0.0]), "{:?}", px(f, 150, 50));
    assert!(near(px(f, 50, 150), [0.0, 0.0, 1.0]), "{:?}", px(f, 50, 150));
    assert!(near(px(f, 150, 150), [1.0, 1.0, 1.0]), "{:?}", px(f, 150, 150));
}

#[test]
fn textureinfo_reports_resolution_and_channels() {
    let dir = temp_dir("texinfo");
    write_png(&dir.join("map.png"), 3, 2, png::ColorType::Rgba, &[128; 24]);
    std::fs::write(
        dir.join("info.sl"),
        "surface info() { float res[2]; float ch = 0; float ok = textureinfo(\"map.png\", \"resolution\", res);\n\
         float ok2 = textureinfo(\"map.png\", \"channels\", ch); float bad = textureinfo(\"none.png\", \"channels\", ch);\n\
         Oi = 1; Ci = color(res[0] + 10 * res[1], ch + 10 * ok * ok2, bad); }",
    )
    .expect("write");
    let d = dir.display();
    let rib = format!(
        "{HEADER}Option \"searchpath\" \"shader\" [\"{d}\"] \"texture\" [\"{d}\"]\nWorldBegin\nSurface \"info\"\n\
         Polygon \"P\" [-1 -1 1  1 -1 1  1 1 1  -1 1 1]\nWorldEnd\n"
    );
    let c = render(&rib);
    std::fs::remove_dir_all(&dir).ok();
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    assert_eq!(&px(&c.frames[0], 100, 100)[..3], &[23.0, 14.0, 0.0]);
}

#[test]
fn displacement_grows_a_sphere_by_its_amount() {
    let dir = temp_dir("disp");
    std::fs::write(dir.join("puff.sl"), "displacement puff(float amount = 0.25;) { P += amount * normalize(N); N = calculatenormal(P); }")
        .expect("write");
    let rib = format!(
        "{HEADER}Option \"searchpath\" \"shader\" [\"{}\"]\nWorldBegin\nSurface \"constant\"\n\
         Attribute \"displacementbound\" \"sphere\" [0.3]\nDisplacement \"puff\" \"float amount\" 0.25\n\
         Translate 0 0 5\nSphere 0.5 -0.5 0.5 360\nWorldEnd\n",
        dir.display()
    );
    let c = render(&rib);
    std::fs::remove_dir_all(&dir).ok();
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    // The disk seen is 0.75 in radius now: coverage pi r^2 / 4.
    let expected = std::f64::consts::PI * 0.75 * 0.75 / 4.0;
    let got = mean(&c.frames[0], 3);
    assert!((got - expected).abs() / expected < 0.01, "{got} vs {expected}");
}

#[test]
fn fog_atmosphere_follows_beer_lambert() {
    let rib = "Format 64 64 1\nProjection \"perspective\" \"fov\" [40]\nPixelSamples 2 2\nPixelFilter \"box\" 1 1\n\
               Display \"mem\" \"framebuffer\" \"rgba\"\nWorldBegin\nSurface \"constant\"\n\
               Atmosphere \"fog\" \"distance\" 2 \"background\" [0 0 0]\n\
               Polygon \"P\" [-5 -5 2  5 -5 2  5 5 2  -5 5 2]\nWorldEnd\n";
    let c = render(rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    // At the centre |I| = 2: Ci = exp(-2 / 2), and the fog is opaque-ish.
    let v = px(&c.frames[0], 32, 32)[0];
    assert!((v - (-1.0f32).exp()).abs() < 0.01, "{v}");
}

#[test]
fn shader_errors_fall_back_to_the_default_surface() {
    let dir = temp_dir("bad");
    std::fs::write(dir.join("broken.sl"), "surface broken() { Ci = nosuch(); }").expect("write");
    let rib = format!(
        "{HEADER}Option \"searchpath\" \"shader\" [\"{}\"]\nWorldBegin\nSurface \"broken\"\n\
         LightSource \"pointlight\" 1 \"float nosuchparam\" 3\nTranslate -0.5 0 5\nSphere 0.25 -0.25 0.25 360\n\
         Surface \"nonexistent\"\nTranslate 1 0 0\nSphere 0.25 -0.25 0.25 360\nWorldEnd\n",
        dir.display()
    );
    let c = render(&rib);
    std::fs::remove_dir_all(&dir).ok();
    // The compile error (with its place), the light's bad parameter and the
    // unknown surface are reported; both spheres are still rendered (with
    // defaultsurface).
    assert!(c.errors.iter().any(|e| e.contains("broken.sl:1:25: error: unknown function 'nosuch'")), "{:?}", c.errors);
    assert!(c.errors.iter().any(|e| e.contains("has no parameter \"nosuchparam\"")), "{:?}", c.errors);
    assert!(c.errors.iter().any(|e| e.contains("cannot find shader \"nonexistent\"")), "{:?}", c.errors);
    let expected = 2.0 * std::f64::consts::PI * 0.0625 / 4.0;
    assert!((mean(&c.frames[0], 3) - expected).abs() / expected < 0.01);
}

#[test]
fn raster_ndc_and_screen_spaces() {
    // A polygon given in raster coordinates covers exactly its pixels.
    let rib = "Format 100 100 1\nProjection \"perspective\" \"fov\" [50]\nClipping 0.1 100\nPixelSamples 4 4\n\
               PixelFilter \"box\" 1 1\nDisplay \"mem\" \"framebuffer\" \"rgba\"\nWorldBegin\n\
               AttributeBegin\nCoordSysTransform \"raster\"\nSurface \"constant\"\n\
               Polygon \"P\" [10 20 0.5  30 20 0.5  30 60 0.5  10 60 0.5]\nAttributeEnd\nWorldEnd\n";
    let c = render(rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let got = mean(&c.frames[0], 3);
    assert!((got - 0.08).abs() < 1e-3, "{got}");
    // In a shader, transform("raster", P) gives pixel positions and
    // transform("NDC", P) the same divided by the resolution.
    let dir = temp_dir("spaces");
    std::fs::write(
        dir.join("where.sl"),
        "surface where() { point r = transform(\"raster\", P); point n = transform(\"NDC\", P);\n\
         Oi = 1; Ci = color(xcomp(r) / 100, ycomp(r) / 100, xcomp(n)); }",
    )
    .expect("write");
    let rib = format!(
        "Format 100 100 1\nProjection \"perspective\" \"fov\" [50]\nPixelSamples 2 2\nPixelFilter \"box\" 1 1\n\
         Option \"searchpath\" \"shader\" [\"{}\"]\nDisplay \"mem\" \"framebuffer\" \"rgba\"\nWorldBegin\n\
         Surface \"where\"\nPolygon \"P\" [-5 -5 3  5 -5 3  5 5 3  -5 5 3]\nWorldEnd\n",
        dir.display()
    );
    let c = render(&rib);
    std::fs::remove_dir_all(&dir).ok();
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    for (x, y) in [(10, 70), (55, 20), (90, 90)] {
        let p = px(&c.frames[0], x, y);
        assert!((p[0] - (x as f32 + 0.5) / 100.0).abs() < 0.01, "{x},{y}: {p:?}");
        assert!((p[1] - (y as f32 + 0.5) / 100.0).abs() < 0.01, "{x},{y}: {p:?}");
        assert!((p[2] - p[0]).abs() < 1e-3, "{x},{y}: {p:?}");
    }
}

#[test]
fn surface_reads_the_displacement_parameters() {
    let dir = temp_dir("msg");
    std::fs::write(dir.join("lift.sl"), "displacement lift(output float height = 0.5;) { P += 0; }").expect("write");
    std::fs::write(
        dir.join("show.sl"),
        "surface show() { float h = 0; float ok = displacement(\"height\", h); Oi = 1; Ci = color(h, ok, 0); }",
    )
    .expect("write");
    let rib = format!(
        "{HEADER}Option \"searchpath\" \"shader\" [\"{}\"]\nWorldBegin\nSurface \"show\"\n\
         Displacement \"lift\" \"float height\" 0.25\nPolygon \"P\" [-1 -1 1  1 -1 1  1 1 1  -1 1 1]\nWorldEnd\n",
        dir.display()
    );
    let c = render(&rib);
    std::fs::remove_dir_all(&dir).ok();
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let p = px(&c.frames[0], 100, 100);
    assert!((p[0] - 0.25).abs() < 1e-5 && (p[1] - 1.0).abs() < 1e-5, "{p:?}");
}

#[test]
fn background_imager_fills_uncovered_pixels() {
    let rib = format!(
        "{HEADER}Imager \"background\" \"color bgcolor\" [0 0 1]\nWorldBegin\nSurface \"constant\"\n\
         Translate 0 0 5\nSphere 0.5 -0.5 0.5 360\nWorldEnd\n"
    );
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let f = &c.frames[0];
    assert_eq!(px(f, 5, 5), [0.0, 0.0, 1.0, 1.0]);
    assert_eq!(px(f, 100, 100), [1.0, 1.0, 1.0, 1.0]);
}

/// A sphere lit by a key and a fill light with the shader `surface` (and
/// optional displacement), 96x96.
fn shader_ball(surface: &str, displacement: Option<&str>, dir: &std::path::Path, out: Option<&std::path::Path>) -> Collect {
    let display = match out {
        Some(p) => format!("Display \"{}\" \"png\" \"rgba\"\nDisplay \"+mem\" \"framebuffer\" \"rgba\"\n", p.display()),
        None => "Display \"mem\" \"framebuffer\" \"rgba\"\n".to_string(),
    };
    let disp = displacement
        .map(|d| format!("Attribute \"displacementbound\" \"sphere\" [0.2]\nDisplacement \"{d}\"\n"))
        .unwrap_or_default();
    let rib = format!(
        "Format 96 96 1\nProjection \"perspective\" \"fov\" [30]\nPixelSamples 2 2\n{display}\
         Option \"searchpath\" \"shader\" [\"{}\"]\nWorldBegin\n\
         LightSource \"ambientlight\" 1 \"intensity\" [0.1]\n\
         LightSource \"distantlight\" 2 \"intensity\" [1] \"from\" [0 0 0] \"to\" [1 -1 1]\n\
         LightSource \"pointlight\" 3 \"intensity\" [6] \"from\" [-2 1 2]\n\
         Color [0.8 0.6 0.4]\nSurface \"{surface}\"\n{disp}Translate 0 0 4\nRotate 60 1 0 0\nSphere 1 -1 1 360\nWorldEnd\n",
        dir.display()
    );
    render(&rib)
}

#[test]
fn corpus_and_shipped_shaders_render() {
    let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sl/tests/corpus");
    let look = std::env::var_os("LICHTSPIEL_LOOK").map(std::path::PathBuf::from);
    let cases: &[(&str, Option<&str>)] = &[
        ("wood", None),
        ("marble", None),
        ("brick", None),
        ("rimlight", None),
        ("plastic", Some("dented")),
        ("phong", None),
        ("gooch", None),
        ("metal", None),
        ("nebula", None),
        ("star_surface", None),
        ("star_prominence", Some("star_prominence_disp")),
        ("star_glow", None),
    ];
    for (surface, disp) in cases {
        let out = look.as_ref().map(|d| d.join(format!("{surface}.png")));
        let c = shader_ball(surface, *disp, &corpus, out.as_deref());
        assert!(c.errors.is_empty(), "{surface}: {:?}", c.errors);
        if out.is_some() {
            // LICHTSPIEL_LOOK=dir writes the pictures, to look at them.
            let (_, errs) = render::output::write_frame(&c.frames[0]);
            assert!(errs.is_empty(), "{errs:?}");
        }
        let f = &c.frames[0];
        // The sphere covers pi r^2 of the screen (r = 1 / (4 tan 15deg) ...):
        // check it is there and that the shader produced light.
        let (r, a) = (mean(f, 0), mean(f, 3));
        assert!(a > 0.01, "{surface}: coverage {a}");
        assert!(r > 0.001, "{surface}: mean red {r}");
    }
}

#[test]
fn shadow_maps_darken_what_the_light_cannot_see() {
    let dir = temp_dir("shadow");
    let d = dir.display();
    // Pass 1: depth from the light at (0, 4, 0) looking down.
    let scene = "AttributeBegin\nTranslate 0 2 0\nSphere 0.5 -0.5 0.5 360\nAttributeEnd\n\
                 Polygon \"P\" [-5 0 -5  5 0 -5  5 0 5  -5 0 5]\n";
    let pass1 = format!(
        "FrameBegin 1\nFormat 256 256 1\nPixelSamples 1 1\nProjection \"perspective\" \"fov\" [90]\n\
         Display \"{d}/light.z\" \"shadow\" \"z\"\nRotate -90 1 0 0\nTranslate 0 -4 0\nWorldBegin\n{scene}WorldEnd\nFrameEnd\n"
    );
    let c = render(&pass1);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let (_, errs) = render::output::write_frame(&c.frames[0]);
    assert!(errs.is_empty(), "{errs:?}");
    // Pass 2: MakeShadow, then the scene from straight above, orthographic,
    // lit by a shadowed spot at the light's place.
    let pass2 = format!(
        "MakeShadow \"{d}/light.z\" \"{d}/light.shd\"\nFormat 120 120 1\nPixelSamples 2 2\nPixelFilter \"box\" 1 1\n\
         Projection \"orthographic\"\nScreenWindow -3 3 -3 3\nDisplay \"mem\" \"framebuffer\" \"rgba\"\n\
         Rotate -90 1 0 0\nTranslate 0 -10 0\nWorldBegin\n\
         LightSource \"shadowspot\" 1 \"from\" [0 4 0] \"to\" [0 0 0] \"coneangle\" [1.2] \"intensity\" [16]\n\
         \"string shadowname\" [\"{d}/light.shd\"]\nSurface \"matte\"\n{scene}WorldEnd\n"
    );
    let c = render(&pass2);
    std::fs::remove_dir_all(&dir).ok();
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let f = &c.frames[0];
    // Image x = world x, image down = world +z; 20 pixels per unit.
    let at = |x: f32, z: f32| px(f, (60.0 + x * 20.0) as usize, (60.0 + z * 20.0) as usize)[0];
    // The sphere's shadow on the floor has a radius of about
    // 4 tan(asin(0.5 / 2)) = 1.03; the sphere itself covers radius 0.5.
    let shadowed = at(0.8, 0.0);
    let lit = at(1.6, 0.0);
    // Lit: 16 / 16 (distance^2) * cos^beam... the spot at 1.6 off-axis.
    assert!(lit > 0.3, "lit {lit}");
    assert!(shadowed < 0.05 * lit, "shadowed {shadowed} vs lit {lit}");
    assert!(at(0.0, 0.8) < 0.05 * lit);
    assert!(at(0.0, -1.6) > 0.3);
}

/// Each bucket dices, shades and samples only the part of a grid that it
/// sees (with a ring of vertices around it, for the shaders' derivatives):
/// the pixels are the same, bit for bit, whatever the bucket size. The
/// shader's colour depends on derivatives of noise, which differ at a
/// grid's edge.
#[test]
fn bucket_size_does_not_change_the_pixels() {
    let dir = temp_dir("bucket_size");
    std::fs::write(
        dir.join("ddnoise.sl"),
        "surface ddnoise() {\n  float n = noise(P * 7);\n  Oi = Os;\n  Ci = Oi * Cs * (0.2 + 4 * abs(Du(n) * du) + 4 * abs(Dv(n) * dv));\n}\n",
    )
    .expect("write shader");
    let mut rib = format!("{HEADER}Option \"searchpath\" \"shader\" [\"{}\"]\nWorldBegin\nSurface \"ddnoise\"\nOpacity 0.4 0.4 0.4\n", dir.display());
    for i in 0..12 {
        let a = i as f32 * 0.9;
        rib.push_str(&format!("AttributeBegin\nTranslate {} {} {}\nSphere 0.35 -0.35 0.35 360\nAttributeEnd\n", a.sin() * 0.5, a.cos() * 0.5, 3.0 + i as f32 * 0.1));
    }
    rib.push_str("WorldEnd\n");
    let with = |b: u32| render(&rib.replace("WorldBegin", &format!("Option \"limits\" \"bucketsize\" [{b} {b}]\nWorldBegin")));
    let one = with(200);
    assert!(one.errors.is_empty(), "{:?}", one.errors);
    assert!(mean(&one.frames[0], 0) > 0.01);
    for b in [16, 24, 48] {
        let c = with(b);
        assert!(c.frames[0].image.rgba == one.frames[0].image.rgba, "buckets of {b} px differ from one bucket");
    }
}

/// Each bucket samples only its own pixels; those within the filter's reach
/// of an edge shared with another bucket are filtered from both sides'
/// samples. Whatever the buckets, every pixel takes the same samples in the
/// same order as in one bucket holding the whole image: the same bits, for
/// separable and radial filters reaching one to three pixels, with buckets
/// narrower than the filter's reach and on a cropped window.
#[test]
fn pixels_on_bucket_edges_take_the_samples_of_both_sides() {
    let mut scene = String::from("WorldBegin\nLightSource \"distantlight\" 1 \"from\" [1 1 -1]\nSurface \"plastic\"\n");
    for i in 0..9 {
        let a = i as f32 * 0.7;
        scene.push_str(&format!(
            "AttributeBegin\nOpacity {o} {o} {o}\nColor {} 0.5 {}\nTranslate {} {} {}\nSphere 0.3 -0.3 0.3 360\nAttributeEnd\n",
            0.3 + 0.07 * i as f32,
            1.0 - 0.08 * i as f32,
            a.sin() * 0.6,
            a.cos() * 0.6,
            3.0 + i as f32 * 0.1,
            o = 0.4 + 0.06 * i as f32,
        ));
    }
    scene.push_str("WorldEnd\n");
    for filter in ["\"gaussian\" 2 2", "\"catmull-rom\" 4 4", "\"sinc\" 6 3", "\"disk\" 3 3"] {
        let base = HEADER.replace("PixelFilter \"box\" 1 1", &format!("PixelFilter {filter}"));
        let with = |extra: &str| {
            let c = render(&format!("{base}{extra}{scene}"));
            assert!(c.errors.is_empty(), "{:?}", c.errors);
            c.frames.into_iter().next().expect("a frame").image
        };
        let one = with("Option \"limits\" \"bucketsize\" [200 200]\n");
        assert!(one.rgba.iter().any(|&v| v > 0.05));
        for (bw, bh) in [(16, 16), (7, 13), (50, 3)] {
            let many = with(&format!("Option \"limits\" \"bucketsize\" [{bw} {bh}]\n"));
            assert!(many.rgba == one.rgba, "{filter}: buckets of {bw} x {bh} px differ from one bucket");
        }
        let crop = "CropWindow 0.13 0.81 0.27 0.9\n";
        let one = with(&format!("Option \"limits\" \"bucketsize\" [200 200]\n{crop}"));
        let many = with(&format!("Option \"limits\" \"bucketsize\" [11 9]\n{crop}"));
        assert!(many.rgba == one.rgba, "{filter}: cropped, buckets of 11 x 9 px differ from one bucket");
    }
}

/// The screen area (in raster pixels) of a sphere of radius `r` centred at
/// camera-space `c`, seen through a perspective camera of `fov` degrees
/// onto `res` pixels square: the ellipse where its silhouette cone meets
/// the image plane, `pi f^2 sin^2 b cos b / (cos^2 t - sin^2 b)^(3/2)`
/// (half angle `b`, `t` the angle of the cone's axis off the view axis).
fn projected_sphere_area(c: [f64; 3], r: f64, fov: f64, res: f64) -> f64 {
    let d = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let (sb, cos_t) = (r / d, c[2] / d);
    let cb = (1.0 - sb * sb).sqrt();
    let f = 0.5 * res / (0.5 * fov.to_radians()).tan();
    std::f64::consts::PI * f * f * sb * sb * cb / (cos_t * cos_t - sb * sb).powf(1.5)
}

#[test]
fn whole_spheres_are_diced_evenly_on_screen() {
    // A whole sphere whose shaders cannot tell its layout is diced as the
    // eye sees it (two caps, each even on screen): at ShadingRate 16 a
    // sphere of 30 pixels' radius takes 2 x 14^2 micropolygons, where its
    // own lattice needs about twice as many. Its coverage is its disk's
    // (orthographic) or its projected ellipse's (perspective, off-axis),
    // two layers of opacity o seen through and one when one-sided, either
    // way out.
    let o = 0.4f32;
    let two = 1.0 - (1.0 - f64::from(o)).powi(2);
    let one_bucket = "Option \"limits\" \"bucketsize\" [200 200]\nPixelSamples 8 8\n";
    let ortho = HEADER.replace("PixelSamples 4 4\n", one_bucket);
    let persp = ortho.replace("ScreenWindow -1 1 -1 1\nProjection \"orthographic\"", "Projection \"perspective\" \"fov\" [30]");
    let frame = |header: &str, place: &str, attrs: &str| {
        let sphere = "AttributeBegin\nTranslate 0.13 -0.21 0\nRotate 37 1 1 0\nSphere 0.3 -0.3 0.3 360\nAttributeEnd\n";
        let rib = format!("{header}WorldBegin\nSurface \"constant\"\nShadingRate 16\nOpacity {o} {o} {o}\n{attrs}{place}{sphere}WorldEnd\n");
        let c = render(&rib);
        assert!(c.errors.is_empty(), "{:?}", c.errors);
        c.frames.into_iter().next().expect("a frame")
    };
    let ortho_area = std::f64::consts::PI * 30.0 * 30.0;
    let persp_area = projected_sphere_area([0.2 + 0.13, 0.15 - 0.21, 2.5], 0.3, 30.0, 200.0);
    // (Squashed to an ellipsoid, its outline is an ellipse of half the
    // area: the caps are found in object space, where it is a sphere.)
    let cases = [
        (&ortho, "Translate 0 0 5\n", ortho_area),
        (&ortho, "Translate 0 0 5\nScale 1 0.5 1\n", 0.5 * ortho_area),
        (&persp, "Translate 0.2 0.15 2.5\n", persp_area),
    ];
    for (header, place, area) in cases {
        let f = frame(header, place, "");
        let mp = f.stats.micropolygons.load(std::sync::atomic::Ordering::Relaxed);
        let side = (area / 16.0).sqrt().ceil() as u64;
        assert!(mp <= 2 * side * side, "{mp} micropolygons for {area:.0} px^2 (two caps of {side}^2)");
        let got = mean(&f, 3) * 200.0 * 200.0;
        assert!((got / (two * area) - 1.0).abs() < 0.005, "{place}: coverage {got:.1} vs {:.1}", two * area);
        for attrs in ["Sides 1\n", "Sides 1\nReverseOrientation\n"] {
            let got = mean(&frame(header, place, attrs), 3) * 200.0 * 200.0;
            let expected = f64::from(o) * area;
            assert!((got / expected - 1.0).abs() < 0.005, "{place}{attrs}: coverage {got:.1} vs {expected:.1}");
        }
    }
}

#[test]
fn spheres_diced_as_the_eye_sees_them_follow_the_cosine_law() {
    // As `lambertian_sphere_follows_the_cosine_law`, but a sphere of 30
    // pixels' radius at ShadingRate 4, which is diced as two caps (about
    // 2 x 2 pixels' micropolygons, each shaded at its corners by the
    // caps' normals): brightness = N . L = -nz, within the shading's
    // interpolation over a micropolygon. That is coarse towards the limb,
    // where N . L changes fastest on screen: micropolygons of 4 pixels
    // there miss the curve by up to 0.08 (measured 0.078; the sphere's
    // own lattice, which dices 2.3 times as many, smaller towards the
    // limb, 0.051), and by 0.017 on average (0.010).
    let f = &lit_sphere(4.0, "Translate 0.1 -0.2 5\nRotate 50 1 0.3 0\n", 0.3);
    let mp = f.stats.micropolygons.load(std::sync::atomic::Ordering::Relaxed);
    assert!(mp < 1000, "{mp} micropolygons: not diced as caps");
    let (worst, mean) = cosine_law_errors(f, (0.1, -0.2), 0.3);
    assert!(worst < 0.09 && mean < 0.02, "deviation from the cosine law: largest {worst}, mean {mean}");
}

/// A RunProgram helper in `dir`: a shell script that logs each request
/// line to `requests.log` and answers data `a` and `b` with `a` and `b`
/// of [`delayed_scene`], anything else with nothing.
#[cfg(unix)]
fn write_helper(dir: &std::path::Path, a: &str, b: &str) -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let script = dir.join("helper.sh");
    let log = dir.join("requests.log");
    std::fs::write(dir.join("a.body"), a).expect("write a.body");
    std::fs::write(dir.join("b.body"), b).expect("write b.body");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\ncd '{d}'\nwhile read detail data; do\n  echo \"$detail $data\" >> '{log}'\n  \
             case \"$data\" in a|b) cat \"$data.body\";; esac\n  printf '\\377'\ndone\n",
            d = dir.display(),
            log = log.display()
        ),
    )
    .expect("write helper.sh");
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).expect("chmod helper.sh");
    script
}

#[cfg(unix)]
fn procedurals_allowed(threads: usize) -> RenderConfig {
    RenderConfig { threads, allow_procedurals: true, ..Default::default() }
}

#[cfg(unix)]
#[test]
fn a_runprogram_procedural_renders_as_its_geometry_inline() {
    let dir = archive_dir("runprogram");
    let inline = delayed_scene(&dir, false);
    let a = "CoordSysTransform \"pivot\"\nTranslate -0.4 0.1 0\nSphere 0.5 -0.5 0.5 360\nColor 0.2 0.9 0.3\nTranslate 0.9 -0.2 0.5\nSphere 0.45 -0.45 0.45 300\n";
    let b = "Opacity 0.5 0.5 0.5\nRotate 30 0 0 1\nDisk 0.3 0.8 360\nAttributeBegin\nSurface \"constant\"\nTranslate 0 0 -0.5\nPatch \"bilinear\" \"P\" [-0.3 -0.3 0 0.3 -0.3 0 -0.3 0.3 0 0.3 0.3 0]\nAttributeEnd\n";
    assert!(inline.contains(a) && inline.contains(b), "the bodies are delayed_scene's");
    let helper = write_helper(&dir, a, b);
    let call = |data: &str, bound: &str| format!("Procedural \"RunProgram\" [\"{} --flag\" \"{data}\"] [{bound}]\n", helper.display());
    let program = delayed_scene(&dir, true)
        .replace(&format!("Procedural \"DelayedReadArchive\" [\"{}\"] [-2.5 2.5 -2 2 3.5 8]\n", dir.join("a.rib").display()), &call("a", "-2.5 2.5 -2 2 3.5 8"))
        .replace(&format!("Procedural \"DelayedReadArchive\" [\"{}\"] [-1 1 -1 1 -1 1]\n", dir.join("b.rib").display()), &call("b", "-1 1 -1 1 -1 1"))
        .replace("Procedural \"DelayedReadArchive\" [\"never-read.rib\"] [20 21 20 21 5 6]\n", &call("never", "20 21 20 21 5 6"));
    assert_eq!(program.matches("RunProgram").count(), 3, "{program}");
    let want = render_with(&inline, RenderConfig { threads: 1, ..Default::default() });
    assert!(want.errors.is_empty(), "{:?}", want.errors);
    for threads in [1, 2] {
        let _ = std::fs::remove_file(dir.join("requests.log"));
        let got = render_with(&program, procedurals_allowed(threads));
        assert!(got.errors.is_empty(), "{:?}", got.errors);
        let (w, g) = (&want.frames[0].image, &got.frames[0].image);
        assert!(w.rgba == g.rgba, "{threads} threads: pixels differ from the inline scene");
        assert!(w.z == g.z, "{threads} threads: depths differ from the inline scene");
        // One request per procedural a bucket reached; the one off screen
        // was never asked for.
        let log = std::fs::read_to_string(dir.join("requests.log")).expect("the helper logged");
        let mut data: Vec<&str> = log.lines().map(|l| l.split_once(' ').expect("detail data").1).collect();
        data.sort_unstable();
        assert_eq!(data, ["a", "b"], "{log}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn a_runprogram_request_gives_the_raster_area_of_its_bound_as_detail() {
    let dir = archive_dir("runprogram-detail");
    let helper = write_helper(&dir, "Sphere 0.25 -0.25 0.25 360\n", "");
    // Orthographic, 200 pixels over [-1, 1]: a bound 1 unit wide and 0.5
    // high covers 100 x 50 pixels.
    let rib = format!(
        "{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0.2 0 5\nProcedural \"RunProgram\" [\"{}\" \"a\"] [-0.5 0.5 -0.25 0.25 -1 1]\nWorldEnd\n",
        helper.display()
    );
    let got = render_with(&rib, procedurals_allowed(2));
    assert!(got.errors.is_empty(), "{:?}", got.errors);
    let log = std::fs::read_to_string(dir.join("requests.log")).expect("the helper logged");
    assert_eq!(log, "5000 a\n");
    // And its sphere was drawn: coverage of a disk of radius 0.25.
    let expected = std::f64::consts::PI * 0.0625 / 4.0;
    let cov = mean(&got.frames[0], 3);
    assert!((cov - expected).abs() / expected < 0.005, "coverage {cov} vs {expected}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn a_failing_runprogram_is_reported_where_it_was_called_and_the_frame_still_renders() {
    let dir = archive_dir("runprogram-fail");
    std::fs::write(dir.join("dies.sh"), "#!/bin/sh\nread line\necho 'Sphere 1 -1 1 360'\nexit 4\n").expect("write dies.sh");
    let rib = format!(
        "{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\n\
         Procedural \"RunProgram\" [\"sh {d}/dies.sh\" \"x\"] [-1 1 -1 1 -1 1]\n\
         Procedural \"RunProgram\" [\"no-such-lichtspiel-helper\" \"x\"] [-1 1 -1 1 -1 1]\n\
         Procedural \"RunProgram\" [\"only one string\"] [-1 1 -1 1 -1 1]\n\
         Disk 0 0.5 360\nWorldEnd\n",
        d = dir.display()
    );
    let got = render_with(&rib, procedurals_allowed(2));
    assert_eq!(got.errors.len(), 3, "{:?}", got.errors);
    // The malformed call is reported as it is read; the others when the
    // buckets reach them, in stream order.
    let e = &got.errors;
    assert!(e[0].starts_with("t.rib:12:1: error: Procedural: RunProgram needs two strings"), "{}", e[0]);
    assert!(e[1].starts_with("t.rib:10:1: error: Procedural: RunProgram \"sh"), "{}", e[1]);
    assert!(e[1].contains("before the \\377") && e[1].contains("exit status: 4"), "{}", e[1]);
    assert!(e[2].starts_with("t.rib:11:1: error: Procedural:") && e[2].contains("cannot run \"no-such-lichtspiel-helper\""), "{}", e[2]);
    // The disk rendered; the dead helper's partial answer was not read.
    let expected = std::f64::consts::PI * 0.25 / 4.0;
    let cov = mean(&got.frames[0], 3);
    assert!((cov - expected).abs() / expected < 0.005, "coverage {cov} vs {expected}");
    // Refused unless allowed, and then nothing is run.
    let refused = render_with(&rib, RenderConfig::default());
    assert!(refused.errors.iter().take(2).all(|e| e.contains("--allow-procedurals")), "{:?}", refused.errors);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Builds the test plugin `src` (in tests/it/plugins) into `out` with the
/// system C compiler and lichtspiel's ri.h.
#[cfg(unix)]
fn build_plugin(src: &str, out: &std::path::Path) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let include = root.join("../../python/lichtspiel/include");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let status = std::process::Command::new(&cc)
        .args(["-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(&include)
        .arg("-o")
        .arg(out)
        .arg(root.join("tests/it/plugins").join(src))
        .status()
        .unwrap_or_else(|e| panic!("the test plugins need a C compiler ({cc}): {e}"));
    assert!(status.success(), "{cc} failed on {src}");
}

#[cfg(unix)]
#[test]
fn a_dynamicload_plugin_renders_as_its_geometry_inline() {
    let dir = archive_dir("dynamicload");
    build_plugin("spheres.c", &dir.join("spheres.so"));
    let log = dir.join("calls.log");
    let head = format!("{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\n");
    let sphere = |x: f32, extra: &str| {
        format!("TransformBegin\nTranslate {x} 0 0\nSphere 0.25 -0.25 0.25 {extra}\nTransformEnd\n")
    };
    let cs = "360 \"varying color Cs\" [1 0 0 0 1 0 0 0 1 1 1 1]";
    let inline = format!(
        "{head}AttributeBegin\nColor 1 0.5 0.25\n{}{}AttributeEnd\nAttributeBegin\nColor 0.25 1 0.5\n{}{}AttributeEnd\n\
         Declare \"grey\" \"uniform float\"\nPolygon \"P\" [-1.5 -1 1 1.5 -1 1 1.5 1 1 -1.5 1 1] \"grey\" [0.5]\nWorldEnd\n",
        sphere(-0.75, cs),
        sphere(-0.25, cs),
        sphere(0.25, "300"),
        sphere(0.75, "300"),
    );
    // Named without ".so", found in the RIB's searchpath.
    let plugin = format!(
        "Option \"searchpath\" \"procedural\" [\"{}\"]\n{head}Procedural \"DynamicLoad\" [\"spheres\" \"4 0.25 {}\"] [-1.5 1.5 -1 1 -1 1]\nWorldEnd\n",
        dir.display(),
        log.display()
    );
    let want = render(&inline);
    assert!(want.errors.is_empty(), "{:?}", want.errors);
    assert!(mean(&want.frames[0], 3) > 0.5, "the square covers most of the frame");
    for threads in [1, 2] {
        let _ = std::fs::remove_file(&log);
        let got = render_with(&plugin, procedurals_allowed(threads));
        assert!(got.errors.is_empty(), "{:?}", got.errors);
        let (w, g) = (&want.frames[0].image, &got.frames[0].image);
        assert!(w.rgba == g.rgba, "{threads} threads: pixels differ from the inline scene");
        assert!(w.z == g.z, "{threads} threads: depths differ from the inline scene");
        // Each procedural subdivided once at the raster area of its bound
        // (300 x 200 and 125 x 50 pixels), and freed once.
        let text = std::fs::read_to_string(&log).expect("the plugin logged");
        let mut lines: Vec<&str> = text.lines().collect();
        lines.sort_unstable();
        assert_eq!(lines, ["free 0-2 0", "free 2-4 0", "subdivide 0-2 60000", "subdivide 2-4 6250"], "{threads} threads");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn dynamicload_errors_name_the_call_and_the_frame_still_renders() {
    let dir = archive_dir("dynamicload-errors");
    build_plugin("no_header.c", &dir.join("bare.so"));
    let rib = format!(
        "{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0 0 5\n\
         Procedural \"DynamicLoad\" [\"{d}/bare.so\" \"\"] [-1 1 -1 1 -1 1]\n\
         Procedural \"DynamicLoad\" [\"no-such-plugin\" \"\"] [-1 1 -1 1 -1 1]\n\
         Procedural \"DynamicLoad\" [\"{d}/bare.so\"] [-1 1 -1 1 -1 1]\n\
         Disk 0 0.5 360\nWorldEnd\n",
        d = dir.display()
    );
    let got = render_with(&rib, procedurals_allowed(2));
    let e = &got.errors;
    assert_eq!(e.len(), 3, "{e:?}");
    assert!(e[0].starts_with("t.rib:10:1: error: Procedural: DynamicLoad: the plugin") && e[0].contains("not built with lichtspiel's ri.h"), "{}", e[0]);
    assert!(e[1].starts_with("t.rib:11:1: error: Procedural: DynamicLoad: cannot find the plugin \"no-such-plugin\""), "{}", e[1]);
    assert!(e[2].starts_with("t.rib:12:1: error: Procedural: DynamicLoad needs two strings"), "{}", e[2]);
    let expected = std::f64::consts::PI * 0.25 / 4.0;
    let cov = mean(&got.frames[0], 3);
    assert!((cov - expected).abs() / expected < 0.005, "coverage {cov} vs {expected}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn a_plugin_hands_on_to_the_builtin_delayed_archive() {
    let dir = archive_dir("dynamicload-archive");
    build_plugin("archive.c", &dir.join("archive.so"));
    std::fs::write(dir.join("disk.rib"), "Disk 0 0.5 360\nSphere 0.3 -0.3 0.3 360\n").expect("write disk.rib");
    let head = format!("{HEADER}WorldBegin\nSurface \"constant\"\nTranslate 0.1 0 5\n");
    let plugin = format!("{head}Procedural \"DynamicLoad\" [\"{d}/archive\" \"{d}/disk.rib\"] [-1 1 -1 1 -1 1]\nWorldEnd\n", d = dir.display());
    let inline = format!("{head}Color 0.25 0.5 1\nDisk 0 0.5 360\nSphere 0.3 -0.3 0.3 360\nWorldEnd\n");
    let want = render(&inline);
    let got = render_with(&plugin, procedurals_allowed(2));
    assert!(want.errors.is_empty() && got.errors.is_empty(), "{:?} {:?}", want.errors, got.errors);
    assert!(want.frames[0].image.rgba == got.frames[0].image.rgba, "pixels differ from the inline scene");
    // The plugin's procedural and the archive it named, both expanded.
    assert_eq!(archive_counts(&got.frames[0]), (2, 2));
    let expected = std::f64::consts::PI * 0.25 / 4.0;
    let cov = mean(&got.frames[0], 3);
    assert!((cov - expected).abs() / expected < 0.005, "coverage {cov} vs {expected}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The requests of tests/it/plugins/shapes.c, written as RIB.
const SHAPES_INLINE: &str = r#"LightSource "distantlight" "L1" "intensity" 0.75 "from" [0 0 -1] "to" [0 0 0]
LightSource "ambientlight" "L2" "intensity" 0.25
Surface "matte" "Kd" 1
TransformBegin Translate -0.75 0.75 0 Cone 0.25 0.2 360 "varying color Cs" [1 0 0 0 1 0 0 0 1 1 1 0] TransformEnd
TransformBegin Translate -0.25 0.75 0 Rotate 90 1 0 0 Cylinder 0.2 -0.2 0.2 270 TransformEnd
TransformBegin Translate 0.25 0.75 0 Disk 0 0.2 360 TransformEnd
TransformBegin Translate 0.75 0.75 0 Torus 0.15 0.0625 0 360 360 TransformEnd
TransformBegin Translate -0.75 0.25 0 Hyperboloid 0.2 -0.1 -0.1 0.1 0.2 0.1 360 TransformEnd
TransformBegin Translate -0.25 0.25 0 Paraboloid 0.2 0 0.25 360 TransformEnd
TransformBegin Translate 0.25 0.25 0 Polygon "P" [-0.2 -0.2 0 0.2 -0.2 0 0.25 0.2 0 -0.2 0.2 0] "varying color Cs" [1 0 0 0 1 0 0 0 1 1 1 0] TransformEnd
TransformBegin Translate 0.75 0.25 0 GeneralPolygon [4 4] "P" [-0.2 -0.2 0 0.2 -0.2 0 0.2 0.2 0 -0.2 0.2 0 -0.1 -0.1 0 -0.1 0.1 0 0.1 0.1 0 0.1 -0.1 0] TransformEnd
TransformBegin Translate -0.75 -0.25 0 PointsPolygons [3 3 3] [0 1 2 0 2 3 0 3 4] "P" [0 0 0 0.2 0 0 0 0.2 0 -0.2 0 0 0 -0.2 0] "uniform float s" [0.25 0.5 1] TransformEnd
TransformBegin Translate -0.25 -0.25 0 PointsGeneralPolygons [2] [4 4] [0 1 2 3 4 5 6 7] "P" [-0.2 -0.2 0 0.2 -0.2 0 0.2 0.2 0 -0.2 0.2 0 -0.1 -0.1 0 -0.1 0.1 0 0.1 0.1 0 0.1 -0.1 0] TransformEnd
TransformBegin Translate 0.25 -0.25 0 Patch "bilinear" "P" [-0.2 -0.2 0 0.2 -0.2 0.1 -0.2 0.2 0.1 0.2 0.2 0] TransformEnd
AttributeBegin Translate 0.75 -0.25 0
Basis "catmull-rom" 1 "catmull-rom" 1
PatchMesh "bicubic" 5 "nonperiodic" 4 "nonperiodic" "P" [MESH] "varying color Cs" [1 0 0 0 1 0 0 0 1 1 1 0 0 1 1 1 0 1]
Translate -1.5 -0.5 -0.5
Curves "cubic" [6] "nonperiodic" "P" [-0.2 -0.2 0 -0.2 -0.2 0 0.2 -0.1 0 -0.2 0.1 0 0.2 0.2 0 0.2 0.2 0] "width" [0.02 0.04 0.04 0.02]
AttributeEnd
TransformBegin Translate -0.25 -0.75 0 NuPatch 4 4 [0 0 0 0 1 1 1 1] 0 1 4 4 [0 0 0 0 1 1 1 1] 0 1 "P" [NURB] TransformEnd
TransformBegin Translate 0.25 -0.75 0 Points "P" [-0.1 0 0 0 0.1 0 0.1 0 0] "constantwidth" 0.05 TransformEnd
AttributeBegin Translate 0.75 -0.75 0 Illuminate "L1" 0 Sphere 0.2 -0.2 0.2 360 AttributeEnd
"#;

#[cfg(unix)]
#[test]
fn every_primitive_a_plugin_can_make_renders_as_it_would_inline() {
    let dir = archive_dir("dynamicload-shapes");
    build_plugin("shapes.c", &dir.join("shapes.so"));
    // The control points as the plugin computes them (in f32).
    let mut mesh = Vec::new();
    for v in 0..4 {
        for u in 0..5 {
            let z = if (u + v) % 2 == 1 { 0.0625f32 } else { 0.0 };
            mesh.push(format!("{} {} {z}", -0.3f32 + 0.15f32 * u as f32, -0.3f32 + 0.2f32 * v as f32));
        }
    }
    let mut nurb = Vec::new();
    for v in 0..4 {
        for u in 0..4 {
            let z = if (u == 1 || u == 2) && (v == 1 || v == 2) { -0.125f32 } else { 0.0 };
            nurb.push(format!("{} {} {z}", -0.2f32 + 0.125f32 * u as f32, -0.2f32 + 0.125f32 * v as f32));
        }
    }
    let body = SHAPES_INLINE.replace("MESH", &mesh.join(" ")).replace("NURB", &nurb.join(" "));
    let head = format!("{HEADER}WorldBegin\nTranslate 0 0 5\n");
    let inline = format!("{head}{body}WorldEnd\n");
    let plugin = format!("{head}Procedural \"DynamicLoad\" [\"{}/shapes.so\" \"\"] [-1 1 -1 1 -1 1]\nWorldEnd\n", dir.display());
    let want = render(&inline);
    assert!(want.errors.is_empty(), "{:?}", want.errors);
    let got = render_with(&plugin, procedurals_allowed(2));
    assert!(got.errors.is_empty(), "{:?}", got.errors);
    let (w, g) = (&want.frames[0].image, &got.frames[0].image);
    let differ = w.rgba.iter().zip(&g.rgba).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "values differ from the inline scene");
    assert!(mean(&want.frames[0], 3) > 0.15, "the shapes are drawn: {}", mean(&want.frames[0], 3));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Where dP/du x dP/dv vanishes (a disk's centre, a paraboloid's apex, a
/// cone's apex, a sphere's pole diced on its lattice) the surface is still
/// shaded with its normal: under a distant light from the eye a disk is
/// uniformly lit (cos-law value 1) right through its centre, and a
/// paraboloid's apex, facing the light, is as bright as anything on it.
#[test]
fn degenerate_points_are_shaded_with_the_surface_normal() {
    let light = "LightSource \"distantlight\" 1 \"from\" [0 0 0] \"to\" [0 0 1] \"intensity\" 1\nSurface \"matte\" \"Ka\" 0 \"Kd\" 1\n";
    let rib = format!("{HEADER}WorldBegin\n{light}Translate 0 0 5\nDisk 0 0.8 360\nWorldEnd\n");
    let c = render(&rib);
    assert!(c.errors.is_empty(), "{:?}", c.errors);
    let fb = &c.frames[0].image;
    let px = |x: usize, y: usize| fb.rgba[(y * fb.width + x) * 4];
    // Every pixel well inside the disk (radius 80 pixels), the centre too.
    let mut darkest = f32::INFINITY;
    for y in 40..160 {
        for x in 40..160 {
            let r = ((x as f32 + 0.5 - 100.0).powi(2) + (y as f32 + 0.5 - 100.0).powi(2)).sqrt();
            // Shading, not coverage: colour over alpha (a rare crack
            // where pieces diced at different rates meet leaves a sample
            // uncovered; see the issue notes).
            let a = fb.rgba[(y * fb.width + x) * 4 + 3];
            if r < 70.0 && a > 0.9 {
                darkest = darkest.min(px(x, y) / a);
            }
        }
    }
    assert!(darkest > 0.999, "a pixel of the lit disk is {darkest}");
    // The paraboloid opens away from the eye: its apex faces the light.
    let rib = format!("{HEADER}WorldBegin\n{light}Translate 0 0 5\nParaboloid 0.8 0 0.8 360\nWorldEnd\n");
    let c = render(&rib);
    let fb = &c.frames[0].image;
    let centre: f32 = (99..101).flat_map(|y| (99..101).map(move |x| (x, y))).map(|(x, y)| fb.rgba[(y * fb.width + x) * 4]).sum::<f32>() / 4.0;
    assert!(centre > 0.99, "the paraboloid's apex is shaded {centre}");
}
