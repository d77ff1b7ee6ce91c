//! Stills and animations of the page's scene, from frames a headless browser
//! captured: the page, opened with `#capture=T0,T1,FPS,W,H`, draws each frame
//! as it draws on screen and lists them as PNG data URLs in its
//! `<pre id="gm-capture">` (read from the browser's `--dump-dom`); this
//! module reads them back and writes PNG files or one animated GIF.

use crate::ViewError;
use base64::Engine;

/// What the page is asked to capture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capture {
    /// First frame's time, s.
    pub from: f64,
    /// Last frame's time, s (equal to `from` for a still).
    pub to: f64,
    /// Frames per second of the animation.
    pub fps: f64,
    /// Width of one run's picture, px.
    pub width: u32,
    /// Height of one run's picture, px.
    pub height: u32,
}

/// Most frames one capture may take (a 60 s animation at 25 fps is 1 500).
pub const MAX_CAPTURE_FRAMES: usize = 2_000;

impl Capture {
    /// Checks the request: finite, ordered times, a positive rate, a size
    /// the browser can draw, and not too many frames.
    pub fn check(&self) -> Result<(), ViewError> {
        let bad = |rule| ViewError::Capture { rule };
        if !(self.from.is_finite() && self.to.is_finite() && self.from >= 0.0) {
            return Err(bad(format!(
                "the times must be finite and >= 0 (got {} to {})",
                self.from, self.to
            )));
        }
        if self.to < self.from {
            return Err(bad(format!(
                "the end {} s is before the start {} s",
                self.to, self.from
            )));
        }
        if !(self.fps > 0.0 && self.fps <= 100.0) {
            return Err(bad(format!("--fps {} must be in (0, 100]", self.fps)));
        }
        if !(16..=4096).contains(&self.width) || !(16..=4096).contains(&self.height) {
            return Err(bad(format!(
                "--size {}x{} must be between 16 and 4096 px each way",
                self.width, self.height
            )));
        }
        if self.frames() > MAX_CAPTURE_FRAMES {
            return Err(bad(format!(
                "{} frames ({} s at {} fps) is more than {MAX_CAPTURE_FRAMES}; \
                 shorten the span or lower --fps",
                self.frames(),
                self.to - self.from,
                self.fps
            )));
        }
        Ok(())
    }

    /// Number of frames: one per `1/fps` from `from` to `to`, both ends included.
    pub fn frames(&self) -> usize {
        ((self.to - self.from) * self.fps + 1e-9).floor() as usize + 1
    }

    /// The URL fragment that asks the page for this capture.
    pub fn fragment(&self) -> String {
        format!(
            "#capture={},{},{},{},{}",
            self.from, self.to, self.fps, self.width, self.height
        )
    }
}

/// The PNG files of a capture, from the page's DOM as the browser dumped it.
pub fn captured_pngs(dom: &str) -> Result<Vec<Vec<u8>>, ViewError> {
    let err = |m: &str| ViewError::Captured(m.to_owned());
    let start = dom
        .find("id=\"gm-capture\"")
        .ok_or_else(|| err("the page has no capture element (not a view.html of this version?)"))?;
    let body = &dom[start..];
    let open = body
        .find('>')
        .ok_or_else(|| err("capture element not closed"))?;
    let close = body
        .find("</pre>")
        .ok_or_else(|| err("capture element not closed"))?;
    let text = &body[open + 1..close];
    if let Some(line) = text.lines().find(|l| l.starts_with("capture-error:")) {
        return Err(ViewError::Captured(format!("the page said: {line}")));
    }
    if !text.contains("capture-done") {
        return Err(err(
            "the page did not finish drawing (the browser stopped it early?)",
        ));
    }
    const PREFIX: &str = "data:image/png;base64,";
    let b64 = base64::engine::general_purpose::STANDARD;
    let frames: Vec<Vec<u8>> = text
        .split_whitespace()
        .filter_map(|w| w.strip_prefix(PREFIX))
        .map(|data| {
            b64.decode(data)
                .map_err(|e| ViewError::Captured(format!("a frame is not base64: {e}")))
        })
        .collect::<Result<_, _>>()?;
    if frames.is_empty() {
        return Err(err("no frames"));
    }
    Ok(frames)
}

/// An RGBA picture.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// RGBA8, row by row.
    pub rgba: Vec<u8>,
}

/// Decodes a PNG into RGBA8.
pub fn decode_png(bytes: &[u8]) -> Result<Picture, ViewError> {
    let fail = |e: png::DecodingError| ViewError::Encode {
        kind: "PNG (decoding)",
        message: e.to_string(),
    };
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().map_err(fail)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| ViewError::Encode {
            kind: "PNG (decoding)",
            message: "picture too large".into(),
        })?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(fail)?;
    buf.truncate(info.buffer_size());
    let rgba = match info.color_type {
        png::ColorType::Rgba => buf,
        png::ColorType::Rgb => buf
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        png::ColorType::GrayscaleAlpha => buf
            .chunks_exact(2)
            .flat_map(|p| [p[0], p[0], p[0], p[1]])
            .collect(),
        png::ColorType::Grayscale => buf.iter().flat_map(|&g| [g, g, g, 255]).collect(),
        png::ColorType::Indexed => {
            return Err(ViewError::Encode {
                kind: "PNG (decoding)",
                message: "indexed colour left after expansion".into(),
            });
        }
    };
    Ok(Picture {
        width: info.width,
        height: info.height,
        rgba,
    })
}

/// One animated GIF of the pictures, `fps` frames per second, looping. One
/// palette for all frames (NeuQuant, trained on a sample of them), and each
/// frame after the first stores only the rectangle that changed, its
/// unchanged pixels transparent: the raster, the labels and the still parts
/// of the scene cost nothing after the first frame.
pub fn gif(pictures: &[Picture], fps: f64) -> Result<Vec<u8>, ViewError> {
    let fail = |m: String| ViewError::Encode {
        kind: "GIF",
        message: m,
    };
    let first = pictures.first().ok_or_else(|| fail("no frames".into()))?;
    let (w, h) = (first.width, first.height);
    let (gw, gh) = (
        u16::try_from(w).map_err(|_| fail(format!("width {w} px is too large")))?,
        u16::try_from(h).map_err(|_| fail(format!("height {h} px is too large")))?,
    );
    if let Some((i, p)) = pictures
        .iter()
        .enumerate()
        .find(|(_, p)| (p.width, p.height) != (w, h) || p.rgba.len() != 4 * (w * h) as usize)
    {
        return Err(fail(format!(
            "frame {i} is {}x{} px, the first {w}x{h}",
            p.width, p.height
        )));
    }
    // Train the palette on up to eight frames, every third pixel.
    let every = pictures.len().div_ceil(8).max(1);
    let sample: Vec<u8> = pictures
        .iter()
        .step_by(every)
        .flat_map(|p| p.rgba.chunks_exact(4).step_by(3).flatten().copied())
        .collect();
    let nq = color_quant::NeuQuant::new(10, 255, &sample);
    let mut palette = nq.color_map_rgb();
    palette.resize(256 * 3, 0);
    const CLEAR: u8 = 255;
    // GIF delays are centiseconds.
    let delay = (100.0 / fps).round().clamp(1.0, 65_535.0) as u16;
    let mut out = Vec::new();
    {
        let mut enc =
            gif::Encoder::new(&mut out, gw, gh, &palette).map_err(|e| fail(e.to_string()))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| fail(e.to_string()))?;
        let mut prev: Option<Vec<u8>> = None;
        for p in pictures {
            let index: Vec<u8> = p
                .rgba
                .chunks_exact(4)
                .map(|c| nq.index_of(c) as u8)
                .collect();
            let (w, h) = (w as usize, h as usize);
            // The rectangle that changed (all of the first frame).
            let (mut x0, mut y0, mut x1, mut y1) = (0, 0, w, h);
            if let Some(prev) = &prev {
                (x0, y0, x1, y1) = (w, h, 0, 0);
                for y in 0..h {
                    for x in 0..w {
                        if index[y * w + x] != prev[y * w + x] {
                            (x0, y0) = (x0.min(x), y0.min(y));
                            (x1, y1) = (x1.max(x + 1), y1.max(y + 1));
                        }
                    }
                }
                if x1 == 0 {
                    (x0, y0, x1, y1) = (0, 0, 1, 1);
                }
            }
            let mut buf = Vec::with_capacity((x1 - x0) * (y1 - y0));
            for y in y0..y1 {
                for x in x0..x1 {
                    let i = index[y * w + x];
                    let same = prev.as_ref().is_some_and(|q| q[y * w + x] == i);
                    buf.push(if same { CLEAR } else { i });
                }
            }
            let frame = gif::Frame {
                delay,
                dispose: gif::DisposalMethod::Keep,
                transparent: prev.as_ref().map(|_| CLEAR),
                left: x0 as u16,
                top: y0 as u16,
                width: (x1 - x0) as u16,
                height: (y1 - y0) as u16,
                buffer: std::borrow::Cow::Owned(buf),
                ..gif::Frame::default()
            };
            enc.write_frame(&frame).map_err(|e| fail(e.to_string()))?;
            prev = Some(index);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_of(w: u32, h: u32, rgba: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            let mut wr = enc.write_header().expect("header");
            wr.write_image_data(rgba).expect("data");
        }
        out
    }

    /// A white picture with a static black bar and a red square at `x`.
    fn scene(x: usize) -> Vec<u8> {
        let (w, h) = (64, 48);
        let mut px = vec![255u8; w * h * 4];
        for y in 0..h {
            for i in 0..w {
                let c: [u8; 4] = if y >= 40 {
                    [0, 0, 0, 255]
                } else if (x..x + 8).contains(&i) && (10..18).contains(&y) {
                    [200, 20, 20, 255]
                } else {
                    [255, 255, 255, 255]
                };
                px[(y * w + i) * 4..][..4].copy_from_slice(&c);
            }
        }
        px
    }

    #[test]
    fn capture_round_trip_and_gif() {
        let frames: Vec<Vec<u8>> = (0..4).map(|k| scene(4 + 12 * k)).collect();
        let b64 = base64::engine::general_purpose::STANDARD;
        let mut dom = String::from("<html><pre id=\"gm-capture\">");
        for f in &frames {
            dom.push_str(&format!(
                "data:image/png;base64,{}\n",
                b64.encode(png_of(64, 48, f))
            ));
        }
        dom.push_str("capture-done</pre></html>");
        let pngs = captured_pngs(&dom).expect("frames");
        assert_eq!(pngs.len(), 4);
        let pics: Vec<Picture> = pngs.iter().map(|p| decode_png(p).expect("png")).collect();
        for (p, f) in pics.iter().zip(&frames) {
            assert_eq!(&p.rgba, f);
        }
        let g = gif(&pics, 10.0).expect("gif");
        // Composite the frames as a viewer does and compare with the pictures.
        let mut dec = gif::DecodeOptions::new();
        dec.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = dec.read_info(std::io::Cursor::new(g)).expect("gif reads");
        let mut canvas = vec![0u8; 64 * 48 * 4];
        let mut n = 0;
        while let Some(f) = dec.read_next_frame().expect("frame") {
            assert_eq!(f.delay, 10);
            if n > 0 {
                // Only the square's old and new places changed.
                assert!(f.width < 64 && f.height <= 8, "{}x{}", f.width, f.height);
            }
            for y in 0..f.height as usize {
                for x in 0..f.width as usize {
                    let src = &f.buffer[(y * f.width as usize + x) * 4..][..4];
                    if src[3] == 0 {
                        continue;
                    }
                    let (cx, cy) = (x + f.left as usize, y + f.top as usize);
                    canvas[(cy * 64 + cx) * 4..][..4].copy_from_slice(src);
                }
            }
            let want = &frames[n];
            let worst = canvas
                .iter()
                .zip(want)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap_or(0);
            assert!(worst <= 12, "frame {n}: a channel off by {worst}");
            n += 1;
        }
        assert_eq!(n, 4);
    }

    #[test]
    fn capture_errors_are_reported() {
        assert!(captured_pngs("<html></html>").is_err());
        let unfinished = "<pre id=\"gm-capture\">data:image/png;base64,AAAA</pre>";
        assert!(captured_pngs(unfinished).is_err());
        let said = "<pre id=\"gm-capture\">capture-error: no such time\ncapture-done</pre>";
        let e = captured_pngs(said).expect_err("page error");
        assert!(e.to_string().contains("no such time"), "{e}");
    }

    #[test]
    fn capture_requests_are_checked() {
        let ok = Capture {
            from: 5.0,
            to: 5.0,
            fps: 10.0,
            width: 800,
            height: 600,
        };
        assert_eq!(ok.frames(), 1);
        assert!(ok.check().is_ok());
        assert_eq!(Capture { to: 15.0, ..ok }.frames(), 101);
        for bad in [
            Capture { to: 4.0, ..ok },
            Capture { fps: 0.0, ..ok },
            Capture { width: 5, ..ok },
            Capture {
                from: f64::NAN,
                ..ok
            },
            Capture { to: 1e4, ..ok },
        ] {
            assert!(bad.check().is_err(), "{bad:?}");
        }
    }
}
