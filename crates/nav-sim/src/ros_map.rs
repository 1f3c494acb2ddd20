//! Loading ROS map_server maps (a small YAML file next to a PGM image) into an
//! [`OccupancyGrid`].
//!
//! Only the map_server keys are read, by hand: `image`, `resolution`, `origin`, `negate`,
//! `occupied_thresh`, `free_thresh` and `mode` (only `trinary`, the default, is supported).
//! A pixel value `p` gives the occupancy `(255 - p) / 255` (or `p / 255` with `negate: 1`);
//! above `occupied_thresh` the cell is occupied, below `free_thresh` it is free, otherwise it is
//! unknown, which counts as occupied unless [`MapFrame::unknown_is_occupied`] says otherwise.
//!
//! Files are read within limits, checked before anything is allocated for them: a YAML file of
//! at most [`MAX_TEXT_FILE_BYTES`], an image of at most [`MAX_MAP_CELLS`] pixels whose header
//! fits in [`MAX_PGM_HEADER_BYTES`], and only as many image bytes as the header's size needs
//! (ASCII images: at most [`MAX_ASCII_BYTES_PER_PIXEL`] a pixel, plus [`MAX_PGM_HEADER_BYTES`]
//! for comments), so memory stays proportional to what the header declares and the data holds.

use std::io::Read;
use std::path::{Path, PathBuf};

use nav_plan::grid::{GridError, OccupancyGrid};

/// Most pixels a map image may have: 16 Mi (a 4096 x 4096 image, 205 m square at 0.05 m a
/// pixel). Building the world of a grid at the limit peaks at about 300 MiB (18 bytes a
/// pixel, measured, most of it the ray caster's distance transform); the shipped maps have at
/// most 3.5 Mi pixels.
pub const MAX_MAP_CELLS: usize = 1 << 24;

/// Largest YAML or TOML file read (map metadata, scenarios): 1 MiB.
pub const MAX_TEXT_FILE_BYTES: u64 = 1 << 20;

/// Longest PGM header (magic, size, maxval and their comments): 64 KiB.
pub const MAX_PGM_HEADER_BYTES: usize = 1 << 16;

/// Most bytes an ASCII (P2) image may take per pixel, separators and comments included, on
/// average (`65535` and a space take 6).
pub const MAX_ASCII_BYTES_PER_PIXEL: usize = 8;

/// Reads at most `limit` bytes of `path`; a longer file is an error, found without reading
/// more than one byte past the limit (so neither a huge file nor an endless stream is held).
pub(crate) fn read_bounded(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    let mut data = Vec::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_end(&mut data)?;
    if data.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("file is larger than the limit of {limit} bytes"),
        ));
    }
    Ok(data)
}

/// Reads a UTF-8 text file of at most [`MAX_TEXT_FILE_BYTES`].
pub(crate) fn read_text_bounded(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, MAX_TEXT_FILE_BYTES)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

/// How the metric frame of a loaded map is set up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapFrame {
    /// Multiplies the YAML resolution (the reference widens passages this way).
    pub resolution_factor: f32,
    /// Put the bottom-left pixel at (0, 0) instead of the YAML origin.
    pub origin_at_zero: bool,
    /// Unknown pixels (between the two thresholds) are walls.
    pub unknown_is_occupied: bool,
}

impl Default for MapFrame {
    fn default() -> Self {
        Self {
            resolution_factor: 1.0,
            origin_at_zero: false,
            unknown_is_occupied: true,
        }
    }
}

/// Why a map could not be loaded; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        cause: std::io::Error,
    },
    /// A YAML line or key is wrong.
    #[error("{}: field `{field}`: {problem}", path.display())]
    Yaml {
        /// The YAML file.
        path: PathBuf,
        /// The key (or `line N` for a line that is no `key: value`).
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// The PGM image is malformed.
    #[error("{}: PGM {field}: {problem}", path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// Which part: `header`, `magic`, `width`, `height`, `maxval` or `pixels`.
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// The scaled resolution or the origin gives no valid grid.
    #[error("{}: field `resolution` {resolution} m times the resolution factor {factor}: {cause}", path.display())]
    Grid {
        /// The YAML file.
        path: PathBuf,
        /// The resolution as written in the file.
        resolution: f32,
        /// The factor the frame multiplied it by.
        factor: f32,
        /// Why the grid was refused.
        cause: GridError,
    },
}

/// The map_server metadata of one YAML file.
#[derive(Debug, Clone, PartialEq)]
pub struct MapMetadata {
    /// The image path, resolved against the YAML file's folder.
    pub image: PathBuf,
    /// Metres per pixel as written in the file.
    pub resolution: f32,
    /// Metric position of the bottom-left pixel (x, y) and the yaw (must be 0).
    pub origin: [f32; 3],
    /// Whether white means occupied.
    pub negate: bool,
    /// Occupancy above which a pixel is a wall.
    pub occupied_thresh: f32,
    /// Occupancy below which a pixel is free.
    pub free_thresh: f32,
}

/// Loads a map_server map: parses the YAML file, reads its PGM image and builds the grid in
/// the frame that `frame` asks for.
pub fn load_ros_map(yaml_path: &Path, frame: &MapFrame) -> Result<OccupancyGrid, MapError> {
    let meta = read_metadata(yaml_path)?;
    let image = read_pgm(&meta.image)?;
    let resolution = meta.resolution * frame.resolution_factor;
    let origin = if frame.origin_at_zero {
        [0.0, 0.0]
    } else {
        [meta.origin[0], meta.origin[1]]
    };
    let (w, h) = (image.width, image.height);
    let mut occupied = vec![false; w * h];
    for row in 0..h {
        // Image rows run top-down; grid row 0 is at the bottom.
        let iy = h - 1 - row;
        for col in 0..w {
            let p = f32::from(image.pixels[row * w + col]) / 255.0;
            let occ = if meta.negate { p } else { 1.0 - p };
            occupied[iy * w + col] = if occ > meta.occupied_thresh {
                true
            } else if occ < meta.free_thresh {
                false
            } else {
                frame.unknown_is_occupied
            };
        }
    }
    OccupancyGrid::from_cells(w, h, resolution, origin, occupied).map_err(|cause| MapError::Grid {
        path: yaml_path.to_path_buf(),
        resolution: meta.resolution,
        factor: frame.resolution_factor,
        cause,
    })
}

/// The farthest a map's origin may lie from (0, 0), in metres along each axis.
pub const MAX_ORIGIN_M: f32 = 1.0e6;

/// Parses the map_server keys of a YAML file; unknown keys and bad values are errors.
pub fn read_metadata(yaml_path: &Path) -> Result<MapMetadata, MapError> {
    let text = read_text_bounded(yaml_path).map_err(|cause| MapError::Io {
        path: yaml_path.to_path_buf(),
        cause,
    })?;
    let err = |field: &str, problem: String| MapError::Yaml {
        path: yaml_path.to_path_buf(),
        field: field.to_string(),
        problem,
    };
    let mut image = None;
    let mut resolution = None;
    let mut origin = None;
    let mut negate = false;
    let mut occupied_thresh = None;
    let mut free_thresh = None;
    let mut seen: Vec<(&str, usize)> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(err(
                &format!("line {}", n + 1),
                "is not `key: value`".into(),
            ));
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() {
            return Err(err(
                &format!("line {}", n + 1),
                "has no key before its `:`".into(),
            ));
        }
        if let Some(&(_, first)) = seen.iter().find(|&&(k, _)| k == key) {
            return Err(err(
                key,
                format!("given twice (lines {first} and {})", n + 1),
            ));
        }
        seen.push((key, n + 1));
        let err = |field: &str, problem: String| err(field, format!("{problem} (line {})", n + 1));
        match key {
            "image" => image = Some(unquote(value).to_string()),
            "resolution" => resolution = Some(parse_positive(value).map_err(|p| err(key, p))?),
            "origin" => origin = Some(parse_origin(value).map_err(|p| err(key, p))?),
            "negate" => {
                negate = match value {
                    "0" | "false" => false,
                    "1" | "true" => true,
                    _ => return Err(err(key, format!("`{value}` is not 0 or 1"))),
                }
            }
            "occupied_thresh" => {
                occupied_thresh = Some(parse_fraction(value).map_err(|p| err(key, p))?)
            }
            "free_thresh" => free_thresh = Some(parse_fraction(value).map_err(|p| err(key, p))?),
            "mode" => {
                if unquote(value) != "trinary" {
                    return Err(err(
                        key,
                        format!("mode `{value}` is not supported (trinary)"),
                    ));
                }
            }
            _ => return Err(err(key, "unknown key".into())),
        }
    }
    let missing = |key: &str| err(key, "missing".into());
    let image = image.ok_or_else(|| missing("image"))?;
    if image.is_empty() {
        return Err(err("image", "is empty".into()));
    }
    let occupied_thresh = occupied_thresh.ok_or_else(|| missing("occupied_thresh"))?;
    let free_thresh = free_thresh.ok_or_else(|| missing("free_thresh"))?;
    if free_thresh > occupied_thresh {
        return Err(err(
            "free_thresh",
            format!("{free_thresh} is above occupied_thresh {occupied_thresh}"),
        ));
    }
    let folder = yaml_path.parent().unwrap_or(Path::new(""));
    Ok(MapMetadata {
        image: folder.join(image),
        resolution: resolution.ok_or_else(|| missing("resolution"))?,
        origin: origin.ok_or_else(|| missing("origin"))?,
        negate,
        occupied_thresh,
        free_thresh,
    })
}

fn unquote(value: &str) -> &str {
    value.trim_matches(|c| c == '"' || c == '\'')
}

fn parse_number(value: &str) -> Result<f32, String> {
    match value.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("`{value}` is not a finite number")),
    }
}

fn parse_positive(value: &str) -> Result<f32, String> {
    let v = parse_number(value)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not positive"))
    }
}

fn parse_fraction(value: &str) -> Result<f32, String> {
    let v = parse_number(value)?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is not in [0, 1]"))
    }
}

fn parse_origin(value: &str) -> Result<[f32; 3], String> {
    let inner = value
        .strip_prefix('[')
        .and_then(|v| v.strip_suffix(']'))
        .ok_or_else(|| format!("`{value}` is not a list [x, y, yaw]"))?;
    let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("has {} entries, expected [x, y, yaw]", parts.len()));
    }
    let origin = [
        parse_number(parts[0])?,
        parse_number(parts[1])?,
        parse_number(parts[2])?,
    ];
    if origin[2] != 0.0 {
        return Err(format!("yaw {} is not supported (only 0)", origin[2]));
    }
    if origin[..2].iter().any(|v| v.abs() > MAX_ORIGIN_M) {
        return Err(format!(
            "({}, {}) is farther than {MAX_ORIGIN_M} m from (0, 0)",
            origin[0], origin[1]
        ));
    }
    Ok(origin)
}

/// A grey image, row-major from the top row, values scaled to 0..=255.
struct GreyImage {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

/// Reads a binary (P5) or ascii (P2) PGM image: the header first, then only the bytes its
/// size needs, after checking that size against [`MAX_MAP_CELLS`].
fn read_pgm(path: &Path) -> Result<GreyImage, MapError> {
    let io = |cause| MapError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let err = |field: &'static str, problem: String| MapError::Image {
        path: path.to_path_buf(),
        field,
        problem,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut data = Vec::new();
    (&mut file)
        .take(MAX_PGM_HEADER_BYTES as u64)
        .read_to_end(&mut data)
        .map_err(io)?;
    // Whether `data` may stop short of the file's end.
    let cut = data.len() == MAX_PGM_HEADER_BYTES;
    let mut cursor = PgmCursor { data: &data, at: 0 };
    let mut token = |field: &'static str| {
        let token = cursor.token();
        if cut && cursor.at >= data.len() {
            return Err(err(
                "header",
                format!("is longer than {MAX_PGM_HEADER_BYTES} bytes before `{field}` ends"),
            ));
        }
        Ok(token)
    };
    let binary = match token("magic")? {
        Some(b"P5") => true,
        Some(b"P2") => false,
        other => {
            let got = other.map_or("nothing".into(), |m| format!("`{}`", lossy_excerpt(m)));
            return Err(err("magic", format!("{got}, expected P5 or P2")));
        }
    };
    let mut header = |field: &'static str| -> Result<usize, MapError> {
        let token = token(field)?.ok_or_else(|| err(field, "missing".into()))?;
        std::str::from_utf8(token)
            .ok()
            .and_then(|t| t.parse::<usize>().ok())
            .filter(|&v| v > 0)
            .ok_or_else(|| {
                err(
                    field,
                    format!("`{}` is not a positive integer", lossy_excerpt(token)),
                )
            })
    };
    let width = header("width")?;
    let height = header("height")?;
    let maxval = header("maxval")?;
    if maxval > 65535 {
        return Err(err("maxval", format!("{maxval} is above 65535")));
    }
    let count = width
        .checked_mul(height)
        .filter(|&n| n <= MAX_MAP_CELLS)
        .ok_or_else(|| {
            err(
                "width",
                format!(
                    "{width} x {height} pixels is more than the limit of {MAX_MAP_CELLS} pixels"
                ),
            )
        })?;
    // Exactly one whitespace byte separates a binary header from the pixels.
    let start = cursor.at + usize::from(binary);
    let bytes_per_pixel = if maxval > 255 { 2 } else { 1 };
    // The most bytes the pixels may take; more in the file is an error for ASCII images and
    // ignored after binary ones. `count` is at most 2^24, so none of this overflows.
    let body_limit = if binary {
        count * bytes_per_pixel
    } else {
        count * MAX_ASCII_BYTES_PER_PIXEL + MAX_PGM_HEADER_BYTES
    };
    let wanted = (start + body_limit + usize::from(!binary)).saturating_sub(data.len());
    if cut {
        file.take(wanted as u64)
            .read_to_end(&mut data)
            .map_err(io)?;
    }
    let body = data.get(start..).unwrap_or(&[]);
    let scale = |v: usize| -> u8 { ((v.min(maxval) * 255 + maxval / 2) / maxval) as u8 };
    let pixels = if binary {
        if body.len() < body_limit {
            return Err(err(
                "pixels",
                format!(
                    "truncated: {} bytes for {width} x {height} pixels of {bytes_per_pixel} byte(s)",
                    body.len()
                ),
            ));
        }
        if bytes_per_pixel == 1 {
            body[..count]
                .iter()
                .map(|&b| scale(usize::from(b)))
                .collect()
        } else {
            body.chunks_exact(2)
                .take(count)
                .map(|b| scale(usize::from(b[0]) << 8 | usize::from(b[1])))
                .collect()
        }
    } else {
        if body.len() > body_limit {
            return Err(err(
                "pixels",
                format!(
                    "take more than {MAX_ASCII_BYTES_PER_PIXEL} bytes a pixel (plus {MAX_PGM_HEADER_BYTES}) for {width} x {height} pixels"
                ),
            ));
        }
        // Every value takes a digit and all but the last a separator: check that the data
        // can hold them before reserving room for them.
        if body.len() < 2 * count - 1 {
            return Err(err(
                "pixels",
                format!(
                    "truncated: {} bytes cannot hold {width} x {height} pixel values",
                    body.len()
                ),
            ));
        }
        let mut cursor = PgmCursor { data: body, at: 0 };
        let mut pixels = Vec::with_capacity(count);
        for i in 0..count {
            let token = cursor.token().ok_or_else(|| {
                err(
                    "pixels",
                    format!("truncated: {i} of {width} x {height} pixels"),
                )
            })?;
            let v = std::str::from_utf8(token)
                .ok()
                .and_then(|t| t.parse::<usize>().ok())
                .filter(|&v| v <= maxval)
                .ok_or_else(|| {
                    err(
                        "pixels",
                        format!(
                            "pixel {i}: `{}` is not an integer in [0, {maxval}]",
                            lossy_excerpt(token)
                        ),
                    )
                })?;
            pixels.push(scale(v));
        }
        pixels
    };
    Ok(GreyImage {
        width,
        height,
        pixels,
    })
}

/// At most the first 32 bytes of `bytes` as text, for quoting a bad token in an error.
fn lossy_excerpt(bytes: &[u8]) -> String {
    const KEEP: usize = 32;
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(KEEP)]);
    if bytes.len() > KEEP {
        format!("{text}...")
    } else {
        text.into_owned()
    }
}

/// Walks PGM header tokens, skipping whitespace and `#` comments.
struct PgmCursor<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> PgmCursor<'a> {
    fn token(&mut self) -> Option<&'a [u8]> {
        loop {
            while self.data.get(self.at).is_some_and(u8::is_ascii_whitespace) {
                self.at += 1;
            }
            if self.data.get(self.at) == Some(&b'#') {
                while self.data.get(self.at).is_some_and(|&b| b != b'\n') {
                    self.at += 1;
                }
                continue;
            }
            break;
        }
        let start = self.at;
        while self
            .data
            .get(self.at)
            .is_some_and(|b| !b.is_ascii_whitespace())
        {
            self.at += 1;
        }
        (self.at > start).then(|| &self.data[start..self.at])
    }
}
