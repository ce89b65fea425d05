//! Pictures of a state: particles as discs coloured by speed, pressure or density, the walls,
//! a colour bar with its unit, and the simulated time. PNG frames, and an animated GIF of them.
//!
//! Drawing is tiny-skia's (anti-aliased discs), text embedded-graphics' built-in bitmap font
//! (so no font file is needed), colours colorous' viridis, GIF encoding the gif crate's.

mod text;

use crate::particle::Particle;
use crate::solver::World;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Transform};

/// What the colour of a particle shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ColorBy {
    #[default]
    Speed,
    Pressure,
    Density,
}

impl ColorBy {
    /// The quantity, its unit, and the fixed range of the colour bar, so that every frame of a
    /// run uses the same scale: speed up to a tenth of the sound speed (the fastest expected
    /// flow), pressure up to that of a 1% compression (ρ0 c0² / 100), density ρ0 ± 3%.
    fn scale(self, world: &World) -> (&'static str, f32, f32) {
        let c0 = world.eos.sound_speed_m_s;
        let rho0 = world.rest_density_kg_m3();
        match self {
            ColorBy::Speed => ("speed m/s", 0.0, 0.1 * c0),
            ColorBy::Pressure => ("pressure Pa", 0.0, 0.01 * rho0 * c0 * c0),
            ColorBy::Density => ("density kg/m3", 0.97 * rho0, 1.03 * rho0),
        }
    }

    fn value(self, p: &Particle) -> f32 {
        match self {
            ColorBy::Speed => p.velocity_m_s.length(),
            ColorBy::Pressure => p.pressure_pa,
            ColorBy::Density => p.density_kg_m3,
        }
    }
}

/// Width of the picture's tank area in pixels; the height follows the tank's aspect, up to
/// [`MAX_HEIGHT_PX`], past which a tall tank is drawn narrower (a frame stays a few MB, and a
/// GIF's 16-bit sides hold it).
const WIDTH_PX: f32 = 720.0;
pub const MAX_HEIGHT_PX: u32 = 1440;
const BAR_PX: f32 = 110.0;
const MARGIN_PX: f32 = 12.0;

fn viridis(t: f32) -> Color {
    let c = colorous::VIRIDIS.eval_continuous(t.clamp(0.0, 1.0) as f64);
    Color::from_rgba8(c.r, c.g, c.b, 255)
}

/// Draws one state.
pub fn draw(particles: &[Particle], world: &World, time_s: f64, color: ColorBy) -> Pixmap {
    let wall_m = world.support_m.max(world.spacing_m);
    let tank = world.boundary.tank_m;
    let scale = ((WIDTH_PX - 2.0 * MARGIN_PX) / (tank.x + 2.0 * wall_m))
        .min((MAX_HEIGHT_PX as f32 - 2.0 * MARGIN_PX) / (tank.y + 2.0 * wall_m));
    // At the bound, the product's rounding can put it a hair above: the bound holds.
    let height = ((tank.y + 2.0 * wall_m) * scale + 2.0 * MARGIN_PX)
        .ceil()
        .min(MAX_HEIGHT_PX as f32) as u32;
    let width = (WIDTH_PX + BAR_PX) as u32;
    let mut pixmap = Pixmap::new(width, height.max(160)).expect("a non-empty picture");
    pixmap.fill(Color::WHITE);
    let height = pixmap.height() as f32;
    // World (m) to pixels: y up, the tank's inner corner at (MARGIN + wall, bottom − wall).
    let to_px = |x: f32, y: f32| {
        (
            MARGIN_PX + (x + wall_m) * scale,
            height - MARGIN_PX - (y + wall_m) * scale,
        )
    };
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    // Walls: the band the boundary particles fill, one support deep.
    paint.set_color_rgba8(150, 150, 150, 255);
    let (x0, y0) = to_px(-wall_m, tank.y + wall_m);
    let (x1, y1) = to_px(tank.x + wall_m, -wall_m);
    let outer = Rect::from_ltrb(x0, y0, x1, y1);
    let (ix0, iy0) = to_px(0.0, tank.y);
    let (ix1, iy1) = to_px(tank.x, 0.0);
    let inner = Rect::from_ltrb(ix0, iy0, ix1, iy1);
    if let (Some(outer), Some(inner)) = (outer, inner) {
        pixmap.fill_rect(outer, &paint, Transform::identity(), None);
        paint.set_color_rgba8(245, 248, 252, 255);
        pixmap.fill_rect(inner, &paint, Transform::identity(), None);
    }
    let (label, lo, hi) = color.scale(world);
    let radius = (0.5 * world.spacing_m * scale).max(0.8);
    for p in particles {
        let (x, y) = to_px(p.position_m.x, p.position_m.y);
        if let Some(circle) = PathBuilder::from_circle(x, y, radius) {
            paint.set_color(viridis((color.value(p) - lo) / (hi - lo)));
            pixmap.fill_path(
                &circle,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }
    // The colour bar, with its range and unit.
    let (bx, by, bh) = (
        WIDTH_PX + 16.0,
        MARGIN_PX + 28.0,
        height - 2.0 * MARGIN_PX - 56.0,
    );
    for i in 0..bh.max(1.0) as u32 {
        let t = 1.0 - i as f32 / bh;
        paint.set_color(viridis(t));
        if let Some(r) = Rect::from_xywh(bx, by + i as f32, 20.0, 1.0) {
            pixmap.fill_rect(r, &paint, Transform::identity(), None);
        }
    }
    text::draw(&mut pixmap, bx - 4.0, MARGIN_PX + 4.0, label);
    text::draw(&mut pixmap, bx + 24.0, by, &format!("{hi:.3}"));
    text::draw(&mut pixmap, bx + 24.0, by + bh - 10.0, &format!("{lo:.3}"));
    text::draw(
        &mut pixmap,
        ix0 + 6.0,
        iy0 + 6.0,
        &format!("t = {time_s:.4} s"),
    );
    pixmap
}

/// Writes a picture as PNG, atomically.
pub fn write_png(pixmap: &Pixmap, path: &Path) -> std::io::Result<()> {
    let png = pixmap.encode_png().map_err(std::io::Error::other)?;
    crate::io::write_atomically(path, |out| std::io::Write::write_all(out, &png))
}

/// An animated GIF written frame by frame into a temporary file, renamed into place when done.
pub struct GifWriter {
    /// Writes the temporary file through a handle of its own: an error is the file system's,
    /// without the temporary's name (tempfile's writer adds it).
    encoder: gif::Encoder<std::io::BufWriter<std::fs::File>>,
    temp: tempfile::NamedTempFile,
    path: std::path::PathBuf,
    size: (u16, u16),
}

impl GifWriter {
    pub fn create(path: &Path, first: &Pixmap) -> std::io::Result<Self> {
        let temp = crate::io::temporary_beside(path)?;
        let side = |pixels: u32| {
            u16::try_from(pixels)
                .map_err(|_| std::io::Error::other("the picture is larger than a GIF can hold"))
        };
        let size = (side(first.width())?, side(first.height())?);
        let file = temp.as_file().try_clone()?;
        let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), size.0, size.1, &[])
            .map_err(gif_error)?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(gif_error)?;
        Ok(Self {
            encoder,
            temp,
            path: path.to_owned(),
            size,
        })
    }

    /// Adds a frame shown for `delay_cs` hundredths of a second.
    pub fn add(&mut self, pixmap: &Pixmap, delay_cs: u16) -> std::io::Result<()> {
        let mut rgba = pixmap.data().to_vec();
        let mut frame = gif::Frame::from_rgba_speed(self.size.0, self.size.1, &mut rgba, 20);
        frame.delay = delay_cs;
        self.encoder.write_frame(&frame).map_err(gif_error)
    }

    pub fn finish(self) -> std::io::Result<()> {
        self.encoder
            .into_inner()?
            .into_inner()
            .map_err(|e| e.into_error())?;
        crate::io::publish(self.temp, &self.path)
    }
}

/// A GIF encoder's error as the I/O error it is, if it is one (its message repeats its cause).
fn gif_error(e: gif::EncodingError) -> std::io::Error {
    match e {
        gif::EncodingError::Io(e) => e,
        other => std::io::Error::other(other),
    }
}
