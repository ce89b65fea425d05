//! Text on a tiny-skia picture with embedded-graphics' built-in 6×10 font: no font file needed.

use embedded_graphics::mono_font::{MonoTextStyle, ascii::FONT_6X10};
use embedded_graphics::pixelcolor::Rgb888;
use embedded_graphics::prelude::*;
use embedded_graphics::text::{Baseline, Text};
use tiny_skia::Pixmap;

/// A pixmap as an embedded-graphics draw target (opaque pixels only).
struct Canvas<'a>(&'a mut Pixmap);

impl OriginDimensions for Canvas<'_> {
    fn size(&self) -> Size {
        Size::new(self.0.width(), self.0.height())
    }
}

impl DrawTarget for Canvas<'_> {
    type Color = Rgb888;
    type Error = std::convert::Infallible;

    fn draw_iter<I: IntoIterator<Item = Pixel<Rgb888>>>(
        &mut self,
        pixels: I,
    ) -> Result<(), Self::Error> {
        let (w, h) = (self.0.width() as i32, self.0.height() as i32);
        let data = self.0.data_mut();
        for Pixel(p, c) in pixels {
            if (0..w).contains(&p.x) && (0..h).contains(&p.y) {
                let i = 4 * (p.y * w + p.x) as usize;
                data[i..i + 4].copy_from_slice(&[c.r(), c.g(), c.b(), 255]);
            }
        }
        Ok(())
    }
}

/// Writes `text` in black with its top-left corner at (x, y) pixels.
pub(super) fn draw(pixmap: &mut Pixmap, x: f32, y: f32, text: &str) {
    let style = MonoTextStyle::new(&FONT_6X10, Rgb888::BLACK);
    let _ = Text::with_baseline(text, Point::new(x as i32, y as i32), style, Baseline::Top)
        .draw(&mut Canvas(pixmap));
}
