//! The painter's primitives with tiny-skia, anti-aliased: projected polygons, shaded boxes
//! with decals, discs, glows. `draw` paints the street with them, `props` the objects.

use tiny_skia::{
    Color, FillRule, GradientStop, LinearGradient, Paint, PathBuilder, Pixmap, Point,
    RadialGradient, Shader, SpreadMode, Transform,
};

use super::camera::SceneCamera;
use super::geom::{Block, Face, FaceQuad, GroundRect, Vec3};
use regseg_core::camera::Camera;

/// A unit 12-gon, written out so discs never depend on the platform's sin/cos.
const UNIT_12: [(f64, f64); 12] = [
    (1.0, 0.0),
    (0.866_025_403_784_438_6, 0.5),
    (0.5, 0.866_025_403_784_438_6),
    (0.0, 1.0),
    (-0.5, 0.866_025_403_784_438_6),
    (-0.866_025_403_784_438_6, 0.5),
    (-1.0, 0.0),
    (-0.866_025_403_784_438_6, -0.5),
    (-0.5, -0.866_025_403_784_438_6),
    (0.0, -1.0),
    (0.5, -0.866_025_403_784_438_6),
    (0.866_025_403_784_438_6, -0.5),
];

/// Which faces of a block a decal goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum On {
    Rear,
    Front,
    /// Left and right.
    Sides,
}

#[derive(Clone, Copy, Debug)]
pub enum DecalShape {
    /// The face-coordinate rectangle `u0..u1` x `v0..v1`.
    Quad,
    /// A disc centred in the rectangle, `radius` metres.
    Disc(f64),
}

/// A window, light, wheel... painted on a face in face coordinates (u along, v up, 0..1).
#[derive(Clone, Copy, Debug)]
pub struct Decal {
    pub on: On,
    pub u: (f64, f64),
    pub v: (f64, f64),
    pub rgb: [u8; 3],
    pub shape: DecalShape,
    /// Emissive at night: drawn unlit-dimmed, with a glow of this colour.
    pub glow: Option<[u8; 3]>,
}

impl Decal {
    pub fn quad(on: On, u: (f64, f64), v: (f64, f64), rgb: [u8; 3]) -> Decal {
        Decal {
            on,
            u,
            v,
            rgb,
            shape: DecalShape::Quad,
            glow: None,
        }
    }
}

pub struct Painter<'a> {
    pub pix: Pixmap,
    pub cam: &'a Camera,
    pub night: bool,
    /// Global light level multiplying every non-emissive colour.
    level: f64,
    /// Direction towards the sun (or, at night, straight up).
    light: Vec3,
}

fn colour(rgb: [u8; 3], f: f64, alpha: f64) -> Color {
    let c = |v: u8| ((v as f64 * f).clamp(0.0, 255.0) / 255.0) as f32;
    Color::from_rgba(
        c(rgb[0]),
        c(rgb[1]),
        c(rgb[2]),
        alpha.clamp(0.0, 1.0) as f32,
    )
    .unwrap_or(Color::BLACK)
}

fn path(pts: &[(f64, f64)]) -> Option<tiny_skia::Path> {
    if pts.len() < 3 {
        return None;
    }
    let mut pb = PathBuilder::new();
    pb.move_to(pts[0].0 as f32, pts[0].1 as f32);
    for p in &pts[1..] {
        pb.line_to(p.0 as f32, p.1 as f32);
    }
    pb.close();
    pb.finish()
}

impl<'a> Painter<'a> {
    pub fn new(cam: &'a Camera, night: bool, overcast: bool) -> Option<Painter<'a>> {
        let light = if night {
            Vec3::new(0.0, -1.0, 0.0)
        } else {
            let l = Vec3::new(0.35, -0.85, -0.4);
            l * (1.0 / l.length())
        };
        Some(Painter {
            pix: Pixmap::new(cam.width, cam.height)?,
            cam,
            night,
            level: match (night, overcast) {
                (true, _) => 0.3,
                (false, true) => 0.9,
                (false, false) => 1.0,
            },
            light,
        })
    }

    /// Fills an image-space polygon; `emissive` colours ignore the light level.
    pub fn fill(&mut self, pts: &[(f64, f64)], rgb: [u8; 3], alpha: f64, emissive: bool) {
        let Some(p) = path(pts) else {
            return;
        };
        let f = if emissive { 1.0 } else { self.level };
        let paint = Paint {
            shader: Shader::SolidColor(colour(rgb, f, alpha)),
            anti_alias: true,
            ..Paint::default()
        };
        self.pix
            .fill_path(&p, &paint, FillRule::Winding, Transform::identity(), None);
    }

    /// Fills a planar 3-D polygon.
    pub fn fill_3d(&mut self, poly: &[Vec3], rgb: [u8; 3], alpha: f64) {
        let pts = self.cam.project_polygon(poly);
        self.fill(&pts, rgb, alpha, false);
    }

    pub fn ground(&mut self, r: &GroundRect, lift: f64, rgb: [u8; 3]) {
        let pts = self.cam.project_ground_rect(r, lift);
        self.fill(&pts, rgb, 1.0, false);
    }

    /// Shade of a face from its outward normal.
    fn shade(&self, normal: Vec3) -> f64 {
        let d = normal.dot(self.light).max(0.0);
        if self.night {
            0.75 + 0.25 * d
        } else {
            0.58 + 0.45 * d
        }
    }

    /// A shaded box with decals on its visible faces.
    pub fn block(&mut self, b: &Block, rgb: [u8; 3], decals: &[Decal]) {
        let faces = b.visible_faces(self.cam.height_m);
        for f in &faces {
            let s = self.shade(f.normal);
            let pts = self.cam.project_polygon(&f.quad);
            self.fill(&pts, scale(rgb, s), 1.0, false);
        }
        for f in &faces {
            let s = self.shade(f.normal);
            for d in decals {
                let hit = matches!(
                    (d.on, f.face),
                    (On::Rear, Face::Rear)
                        | (On::Front, Face::Front)
                        | (On::Sides, Face::Left | Face::Right)
                );
                if hit {
                    self.decal(f, d, s);
                }
            }
        }
    }

    fn decal(&mut self, f: &FaceQuad, d: &Decal, shade: f64) {
        let poly: Vec<Vec3> = match d.shape {
            DecalShape::Quad => vec![
                f.at(d.u.0, d.v.0),
                f.at(d.u.1, d.v.0),
                f.at(d.u.1, d.v.1),
                f.at(d.u.0, d.v.1),
            ],
            DecalShape::Disc(r) => {
                let [a, b, _, top] = f.quad;
                let (len, h) = ((b - a).length(), (top - a).length());
                let (cu, cv) = ((d.u.0 + d.u.1) / 2.0, (d.v.0 + d.v.1) / 2.0);
                UNIT_12
                    .iter()
                    .map(|&(c, s)| f.at(cu + c * r / len, cv + s * r / h))
                    .collect()
            }
        };
        let pts = self.cam.project_polygon(&poly);
        match (d.glow, self.night) {
            (Some(g), true) => {
                self.fill(&pts, g, 1.0, true);
                let c = f.at((d.u.0 + d.u.1) / 2.0, (d.v.0 + d.v.1) / 2.0);
                self.glow(c, 0.9, g, 0.55);
            }
            _ => self.fill(&pts, scale(d.rgb, shade), 1.0, false),
        }
    }

    /// A disc of `radius` metres facing the camera, centred on a 3-D point.
    pub fn disc(&mut self, centre: Vec3, radius: f64, rgb: [u8; 3]) {
        if centre.z <= super::camera::NEAR {
            return;
        }
        let (x, y) = self.cam.project(centre);
        let r = self.cam.scale_at(centre.z) * radius;
        let pts: Vec<(f64, f64)> = UNIT_12
            .iter()
            .map(|&(c, s)| (x + c * r, y + s * r))
            .collect();
        self.fill(&pts, rgb, 1.0, false);
    }

    /// A soft radial light around a 3-D point (night only has any visible effect).
    pub fn glow(&mut self, centre: Vec3, radius: f64, rgb: [u8; 3], strength: f64) {
        if centre.z <= super::camera::NEAR {
            return;
        }
        let (x, y) = self.cam.project(centre);
        let r = (self.cam.scale_at(centre.z) * radius).max(2.0);
        self.radial(x, y, r, 1.0, rgb, strength);
    }

    /// A radial gradient ellipse (radii `r` and `r * squash`) fading to transparent.
    pub fn radial(&mut self, x: f64, y: f64, r: f64, squash: f64, rgb: [u8; 3], strength: f64) {
        let (w, h) = (self.cam.width as f64, self.cam.height as f64);
        if x + r < 0.0 || x - r > w || y + r * squash < 0.0 || y - r * squash > h {
            return;
        }
        let stops = vec![
            GradientStop::new(0.0, colour(rgb, 1.0, strength)),
            GradientStop::new(1.0, colour(rgb, 1.0, 0.0)),
        ];
        let ts = Transform::from_row(
            1.0,
            0.0,
            0.0,
            squash as f32,
            0.0,
            (y * (1.0 - squash)) as f32,
        );
        let c = Point::from_xy(x as f32, y as f32);
        let Some(shader) = RadialGradient::new(c, c, r as f32, stops, SpreadMode::Pad, ts) else {
            return;
        };
        let Some(rect) = tiny_skia::Rect::from_ltrb(
            (x - r) as f32,
            (y - r * squash) as f32,
            (x + r) as f32,
            (y + r * squash) as f32,
        ) else {
            return;
        };
        let paint = Paint {
            shader,
            anti_alias: true,
            ..Paint::default()
        };
        self.pix
            .fill_rect(rect, &paint, Transform::identity(), None);
    }

    /// A vertical linear gradient over an image rectangle.
    pub fn vertical_gradient(&mut self, y0: f64, y1: f64, top: [u8; 3], bottom: [u8; 3]) {
        let w = self.cam.width as f32;
        let stops = vec![
            GradientStop::new(0.0, colour(top, self.level, 1.0)),
            GradientStop::new(1.0, colour(bottom, self.level, 1.0)),
        ];
        let shader = LinearGradient::new(
            Point::from_xy(0.0, y0 as f32),
            Point::from_xy(0.0, y1 as f32),
            stops,
            SpreadMode::Pad,
            Transform::identity(),
        )
        .unwrap_or(Shader::SolidColor(colour(bottom, self.level, 1.0)));
        if let Some(rect) = tiny_skia::Rect::from_ltrb(0.0, y0 as f32, w, y1 as f32) {
            let paint = Paint {
                shader,
                ..Paint::default()
            };
            self.pix
                .fill_rect(rect, &paint, Transform::identity(), None);
        }
    }

    /// RGB bytes, row-major (every pixel is opaque, so premultiplied equals straight).
    pub fn into_rgb(self) -> Vec<u8> {
        self.pix
            .data()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect()
    }
}

pub fn scale(rgb: [u8; 3], f: f64) -> [u8; 3] {
    rgb.map(|v| (v as f64 * f).clamp(0.0, 255.0) as u8)
}
