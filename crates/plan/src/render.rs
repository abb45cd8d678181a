//! Pictures of a plan: the path and the car's outline drawn over the camera image, and a
//! bird's-eye view of the ground grid (region, unknown cells, road, obstacles, path, car
//! footprints), one pixel per 0.1 m cell with the far end at the top.

use anyhow::Context;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

use super::PlanOutcome;
use super::geometry::{OrientedRect, Pose};
use super::report::sample_path;
use super::world::car_rect;

/// Car outlines are drawn this often along the path, metres.
const FOOTPRINT_EVERY: f64 = 3.0;

fn paint(rgba: [u8; 4]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(rgba[0], rgba[1], rgba[2], rgba[3]));
    p.anti_alias = true;
    p
}

fn polyline(pts: &[(f32, f32)], close: bool) -> Option<tiny_skia::Path> {
    let mut b = PathBuilder::new();
    let (first, rest) = pts.split_first()?;
    b.move_to(first.0, first.1);
    for p in rest {
        b.line_to(p.0, p.1);
    }
    if close {
        b.close();
    }
    b.finish()
}

/// Poses along the plan's path (every 0.1 m), empty when there is none.
fn path_poses(o: &PlanOutcome) -> Vec<Pose> {
    o.planned
        .as_ref()
        .map(|p| {
            sample_path(&p.motions)
                .iter()
                .map(|q| Pose::new(q.x, q.z, q.heading))
                .collect()
        })
        .unwrap_or_default()
}

/// Poses where car outlines are drawn: every few metres, and the end.
fn footprint_poses(path: &[Pose]) -> Vec<Pose> {
    let every = (FOOTPRINT_EVERY / super::report::PATH_STEP).round() as usize;
    let mut out: Vec<Pose> = path.iter().step_by(every.max(1)).copied().collect();
    if let Some(last) = path.last() {
        out.push(*last);
    }
    out
}

/// The path over the image (RGB, the camera's size), with the region tinted.
pub fn on_image(o: &PlanOutcome, rgb: &[u8], region: Option<&[u8]>) -> anyhow::Result<Vec<u8>> {
    let cam = &o.report.camera.camera;
    let (w, h) = (cam.width, cam.height);
    let mut pm = Pixmap::new(w, h).context("image size is zero")?;
    let n = w as usize * h as usize;
    if rgb.len() < n * 3 {
        anyhow::bail!(
            "image has {} bytes, {}x{} RGB needs {}",
            rgb.len(),
            w,
            h,
            n * 3
        );
    }
    for (i, px) in pm.data_mut().chunks_exact_mut(4).enumerate() {
        let mut c = [rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]];
        if region.is_some_and(|r| r.get(i).is_some_and(|&v| v != 0)) {
            c = [c[0] / 2, (c[1] / 2).saturating_add(110), c[2] / 2];
        }
        px.copy_from_slice(&[c[0], c[1], c[2], 255]);
    }
    let proj = cam.ground_projector();
    let to_image = |x: f64, z: f64| proj.project(x, z).map(|(u, v)| (u as f32, v as f32));
    let path = path_poses(o);
    let ident = Transform::identity();
    for p in footprint_poses(&path) {
        let pts: Option<Vec<(f32, f32)>> = car_rect(&p)
            .corners()
            .iter()
            .map(|c| to_image(c.0, c.1))
            .collect();
        if let Some(poly) = pts.as_deref().and_then(|p| polyline(p, true)) {
            let stroke = Stroke {
                width: 2.0,
                ..Stroke::default()
            };
            pm.stroke_path(&poly, &paint([255, 255, 255, 200]), &stroke, ident, None);
        }
    }
    // Only the part of the path in front of the camera can be drawn.
    let pts: Vec<(f32, f32)> = path.iter().filter_map(|p| to_image(p.x, p.z)).collect();
    if let Some(line) = polyline(&pts, false) {
        let scale = (w as f32 / 1600.0).max(0.25);
        for (width, rgba) in [(9.0, [20, 20, 60, 220]), (5.0, [40, 150, 255, 255])] {
            let stroke = Stroke {
                width: width * scale,
                line_cap: tiny_skia::LineCap::Round,
                line_join: tiny_skia::LineJoin::Round,
                ..Stroke::default()
            };
            pm.stroke_path(&line, &paint(rgba), &stroke, ident, None);
        }
    }
    if let Some(g) = &o.goal
        && let Some((u, v)) = to_image(g.pose.x, g.pose.z)
        && let Some(c) = PathBuilder::from_circle(u, v, 6.0 * (w as f32 / 1600.0).max(0.5))
    {
        pm.fill_path(
            &c,
            &paint([255, 200, 0, 255]),
            FillRule::Winding,
            ident,
            None,
        );
    }
    pm.encode_png().context("encoding the plan image")
}

/// The bird's-eye view, one pixel per grid cell, as a PNG.
pub fn birds_eye(o: &PlanOutcome) -> anyhow::Result<Vec<u8>> {
    birds_eye_pixmap(o)?
        .encode_png()
        .context("encoding the bird's-eye view")
}

/// The bird's-eye view as opaque RGBA (width, height, bytes): the app shows it as is.
pub fn birds_eye_rgba(o: &PlanOutcome) -> anyhow::Result<(u32, u32, Vec<u8>)> {
    let pm = birds_eye_pixmap(o)?;
    Ok((pm.width(), pm.height(), pm.take()))
}

fn birds_eye_pixmap(o: &PlanOutcome) -> anyhow::Result<Pixmap> {
    let spec = o.grid.spec;
    let (w, h) = (spec.nx as u32, spec.nz as u32);
    let mut pm = Pixmap::new(w, h).context("grid size is zero")?;
    let data = pm.data_mut();
    for i in 0..spec.len() {
        let (ix, iz) = (i % spec.nx, i / spec.nx);
        // Far cells at the top.
        let px = ((spec.nz - 1 - iz) * spec.nx + ix) * 4;
        let v = o.grid.values[i];
        let off = o.world.off_road.as_ref().is_some_and(|off| off[i]);
        let c = if !o.projection.known(i) {
            if o.projection.below_image(i) {
                [70, 70, 78]
            } else {
                [40, 40, 44]
            }
        } else if v >= o.threshold {
            let g = (120.0 + 135.0 * v.clamp(0.0, 1.0)) as u8;
            [30, g, 60]
        } else if off {
            [96, 84, 70]
        } else {
            let s = (150.0 + 60.0 * v.clamp(0.0, 1.0)) as u8;
            [s, s, s]
        };
        data[px..px + 4].copy_from_slice(&[c[0], c[1], c[2], 255]);
    }
    // Ground (x, z) to bird's-eye pixels.
    let to_px = |x: f64, z: f64| {
        (
            ((x - spec.x0) / spec.cell) as f32,
            (spec.nz as f64 - (z - spec.z0) / spec.cell) as f32,
        )
    };
    let rect = |r: &OrientedRect| {
        let c: Vec<(f32, f32)> = r.corners().iter().map(|c| to_px(c.0, c.1)).collect();
        polyline(&c, true)
    };
    let ident = Transform::identity();
    for ob in &o.world.obstacles {
        if let Some(p) = rect(ob) {
            pm.fill_path(
                &p,
                &paint([220, 40, 40, 200]),
                FillRule::Winding,
                ident,
                None,
            );
        }
    }
    let path = path_poses(o);
    let thin = Stroke {
        width: 1.5,
        ..Stroke::default()
    };
    for p in footprint_poses(&path) {
        if let Some(poly) = rect(&car_rect(&p)) {
            pm.stroke_path(&poly, &paint([255, 255, 255, 230]), &thin, ident, None);
        }
    }
    if let Some(poly) = rect(&car_rect(&o.start)) {
        pm.stroke_path(&poly, &paint([255, 255, 0, 255]), &thin, ident, None);
    }
    let pts: Vec<(f32, f32)> = path.iter().map(|p| to_px(p.x, p.z)).collect();
    if let Some(line) = polyline(&pts, false) {
        let stroke = Stroke {
            width: 3.0,
            line_join: tiny_skia::LineJoin::Round,
            ..Stroke::default()
        };
        pm.stroke_path(&line, &paint([40, 150, 255, 255]), &stroke, ident, None);
    }
    if let Some(g) = &o.goal {
        let (u, v) = to_px(g.pose.x, g.pose.z);
        if let Some(c) = PathBuilder::from_circle(u, v, 5.0) {
            pm.fill_path(
                &c,
                &paint([255, 200, 0, 255]),
                FillRule::Winding,
                ident,
                None,
            );
        }
    }
    Ok(pm)
}
