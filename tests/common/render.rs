//! Shared helpers for the render tests: run the binary, plan the paper
//! scenario once per test binary, decode PNGs.

#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

pub fn dhole(args: &[&std::ffi::OsStr]) -> Output {
    crate::common::dhole()
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run dhole")
}

pub fn run_ok(args: &[&std::ffi::OsStr]) -> Output {
    let out = dhole(args);
    assert!(
        out.status.success(),
        "dhole {:?} failed: {}",
        args,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

pub fn paper_mission() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml")
}

/// `dhole plan missions/paper.toml --algo ALGO --no-render` once per test
/// binary; returns the plan.json.
pub fn paper_plan(algo: &str) -> PathBuf {
    static IDOA: OnceLock<PathBuf> = OnceLock::new();
    static DOA: OnceLock<PathBuf> = OnceLock::new();
    let cell = if algo == "doa" { &DOA } else { &IDOA };
    cell.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("render-{}", std::process::id()))
            .join(algo);
        run_ok(&[
            "plan".as_ref(),
            paper_mission().as_os_str(),
            "--algo".as_ref(),
            algo.as_ref(),
            "--out".as_ref(),
            dir.as_os_str(),
            "--no-render".as_ref(),
            "--quiet".as_ref(),
        ]);
        dir.join("plan.json")
    })
    .clone()
}

/// Decoded RGB(A) picture.
pub struct Picture {
    pub width: u32,
    pub height: u32,
    /// Bytes per pixel.
    pub bpp: usize,
    pub data: Vec<u8>,
}

impl Picture {
    pub fn rgb(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * self.bpp;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    pub fn distinct_colours(&self) -> usize {
        let mut set = std::collections::HashSet::new();
        for y in 0..self.height {
            for x in 0..self.width {
                set.insert(self.rgb(x, y));
            }
        }
        set.len()
    }

    /// Centre of the largest 4-connected blob of exactly `colour`.
    pub fn blob_centre(&self, colour: [u8; 3]) -> Option<(f64, f64)> {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut seen = vec![false; w * h];
        let mut best: Option<(usize, f64, f64)> = None;
        for start in 0..w * h {
            if seen[start] || self.rgb((start % w) as u32, (start / w) as u32) != colour {
                continue;
            }
            let mut stack = vec![start];
            seen[start] = true;
            let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
            while let Some(p) = stack.pop() {
                let (x, y) = (p % w, p / w);
                n += 1;
                sx += x as f64;
                sy += y as f64;
                let mut push = |q: usize| {
                    if !seen[q] && self.rgb((q % w) as u32, (q / w) as u32) == colour {
                        seen[q] = true;
                        stack.push(q);
                    }
                };
                if x > 0 {
                    push(p - 1);
                }
                if x + 1 < w {
                    push(p + 1);
                }
                if y > 0 {
                    push(p - w);
                }
                if y + 1 < h {
                    push(p + w);
                }
            }
            if best.is_none_or(|b| n > b.0) {
                best = Some((n, sx / n as f64, sy / n as f64));
            }
        }
        best.map(|b| (b.1, b.2))
    }
}

pub fn read_png(file: &Path) -> Picture {
    let f = std::fs::File::open(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let decoder = png::Decoder::new(std::io::BufReader::new(f));
    let mut reader = decoder.read_info().expect("PNG header");
    let mut data = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut data).expect("PNG data");
    data.truncate(info.buffer_size());
    let bpp = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected colour type {other:?}"),
    };
    Picture {
        width: info.width,
        height: info.height,
        bpp,
        data,
    }
}
