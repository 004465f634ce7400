//! Sharded renders for batch engines (Slurm job arrays, Kubernetes Indexed Jobs, GNU
//! parallel): `beatnote render SCENE --shard I/N` renders one contiguous range of
//! pixels to a part file, `beatnote merge --scene SCENE PARTS…` joins the parts into the
//! EXR and PNG the unsharded render writes, byte for byte.
//!
//! Why pixel ranges and not sample ranges: every pixel is independent (its random
//! streams are keyed by absolute pixel; one invocation accumulates its samples in
//! order), so a pixel decodes bit for bit the same whichever shard renders it, and a
//! part only has to carry the 32-byte decoded record of each of its pixels. Splitting
//! samples instead would make the merge re-add f32 histogram sums in another order (not
//! byte-identical) and carry whole histograms. The only image-wide quantity, the
//! validity mask's amplitude floor, is computed at merge time from every pixel.
//!
//! # Part file format (version 1)
//!
//! Little-endian throughout.
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `BEATPART` |
//! | 4 | format version (`u32`, 1) |
//! | 4 | bytes per pixel record (`u32`, 32) |
//! | 8 | scene fingerprint (`u64`, FNV-1a of the resolved scene: [`scene_fingerprint`]) |
//! | 8 | seed (`u64`) |
//! | 4 ×7 | spp, width, height, shard index I, shard count N, first pixel, end pixel (`u32`) |
//! | 4 + n | beatnote version (`u32` length, UTF-8) |
//! | 4 + n | adapter that rendered the part (`u32` length, UTF-8) |
//! | 32 × (end − first) | the pixels' `DecodedPixel` records, row-major: `depth_m`, `path_m`, `phase_cycles` (f32), `wraps` (i32), `amplitude`, `truth_depth_m` (f32), `flags`, `overflow_samples` (u32) |
//! | 8 | FNV-1a 64 of every byte before it |
//!
//! Shard I of N holds pixels `[I·P/N, (I+1)·P/N)` (P = width·height, integer division),
//! so the parts tile the image exactly and differ in size by at most one pixel.

use std::collections::BTreeMap;
use std::fmt::{self, Write as _};
use std::io::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use beatnote_gpu::layout::DecodedPixel;
use beatnote_scene::Scene;

use crate::images::{count_valid, validity, write_depth_outputs};

/// First bytes of every part file.
pub const PART_MAGIC: &[u8; 8] = b"BEATPART";
/// Part file format this build writes and reads.
pub const PART_FORMAT_VERSION: u32 = 1;
/// Bytes per pixel record.
pub const RECORD_BYTES: u32 = 32;

// The part format stores the record field by field: a change to the layout must change
// the format (and PART_FORMAT_VERSION) too.
const _: () = assert!(std::mem::size_of::<DecodedPixel>() == RECORD_BYTES as usize);

/// `I/N`: shard I (0-based) of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let hint = "expected I/N with 0 ≤ I < N, e.g. --shard 3/8 or --shard \"$SLURM_ARRAY_TASK_ID/8\" \
                    (Kubernetes Indexed Jobs: \"$JOB_COMPLETION_INDEX/8\")";
        let Some((i, n)) = s.trim().split_once('/') else {
            return Err(format!("{s:?}: {hint}"));
        };
        let (i, n) = (i.trim(), n.trim());
        if i.is_empty() {
            return Err(format!(
                "{s:?}: the shard index before '/' is empty: is the variable you expanded \
                 (SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX) set in this shell? {hint}"
            ));
        }
        let index: u32 = i
            .parse()
            .map_err(|_| format!("{s:?}: shard index {i:?} is not a whole number; {hint}"))?;
        let count: u32 = n
            .parse()
            .map_err(|_| format!("{s:?}: shard count {n:?} is not a whole number; {hint}"))?;
        if count == 0 {
            return Err(format!("{s:?}: the shard count must be at least 1; {hint}"));
        }
        if index >= count {
            return Err(format!(
                "{s:?}: shard index {index} is not below the count {count} (indices are 0-based: \
                 a Slurm array for 8 shards is --array=0-7); {hint}"
            ));
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The pixels of this shard in an image of `total` pixels: `[I·P/N, (I+1)·P/N)`.
    pub fn range(&self, total: u32) -> Range<u32> {
        let at = |i: u32| (i as u64 * total as u64 / self.count as u64) as u32;
        at(self.index)..at(self.index + 1)
    }

    /// `<name>.part-I-of-N.bin`.
    pub fn file_name(&self, output_name: &str) -> String {
        format!("{output_name}.part-{}-of-{}.bin", self.index, self.count)
    }
}

/// 64-bit FNV-1a, fed through `fmt::Write` as well so a `Debug` rendering can be hashed
/// without building the string.
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 = (self.0 ^ x as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

impl fmt::Write for Fnv {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.bytes(s.as_bytes());
        Ok(())
    }
}

/// Fingerprint of everything in a resolved scene that can change a rendered pixel:
/// camera (spp included), seed, integrator, lights, materials, film, sensor and every
/// triangle (loaded from the meshes, so an edited mesh changes it too). Where the scene
/// file lives and where it writes (`source`, `[output]`) are left out, so nodes that
/// mount the scene at different paths or render with different `--out` still agree.
pub fn scene_fingerprint(scene: &Scene) -> u64 {
    let mut rest = scene.clone();
    rest.source = None;
    rest.output.directory = PathBuf::new();
    rest.output.name = String::new();
    let geometry = std::mem::take(&mut rest.geometry);
    let mut h = Fnv::new();
    h.bytes(b"beatnote scene fingerprint v1\n");
    write!(h, "{rest:?} {:?}", geometry.frame).expect("hashing never fails");
    h.bytes(&(geometry.triangles.len() as u64).to_le_bytes());
    for tri in &geometry.triangles {
        for v in tri {
            for c in [v.x, v.y, v.z] {
                h.bytes(&c.to_bits().to_le_bytes());
            }
        }
    }
    for m in &geometry.material_index {
        h.bytes(&m.to_le_bytes());
    }
    h.0
}

/// One part file, read or about to be written.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub fingerprint: u64,
    pub seed: u64,
    pub spp: u32,
    pub width: u32,
    pub height: u32,
    pub shard: Shard,
    pub range: Range<u32>,
    pub beatnote_version: String,
    pub adapter: String,
    /// The range's decoded pixels, in order.
    pub pixels: Vec<DecodedPixel>,
}

fn pixel_words(p: &DecodedPixel) -> [u32; 8] {
    [
        p.depth_m.to_bits(),
        p.path_m.to_bits(),
        p.phase_cycles.to_bits(),
        p.wraps as u32,
        p.amplitude.to_bits(),
        p.truth_depth_m.to_bits(),
        p.flags,
        p.overflow_samples,
    ]
}

fn pixel_from_words(w: [u32; 8]) -> DecodedPixel {
    DecodedPixel {
        depth_m: f32::from_bits(w[0]),
        path_m: f32::from_bits(w[1]),
        phase_cycles: f32::from_bits(w[2]),
        wraps: w[3] as i32,
        amplitude: f32::from_bits(w[4]),
        truth_depth_m: f32::from_bits(w[5]),
        flags: w[6],
        overflow_samples: w[7],
    }
}

/// Reads a part file's fields front to back; running out is the file being truncated.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.0.len() < n {
            return Err("the file is truncated (an interrupted copy?)".into());
        }
        let (a, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(a)
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| "a header string is not UTF-8 (a corrupt file?)".to_string())
    }
}

impl Part {
    /// The file's bytes (format above).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(128 + self.pixels.len() * RECORD_BYTES as usize);
        b.extend_from_slice(PART_MAGIC);
        for v in [PART_FORMAT_VERSION, RECORD_BYTES] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&self.fingerprint.to_le_bytes());
        b.extend_from_slice(&self.seed.to_le_bytes());
        for v in [
            self.spp,
            self.width,
            self.height,
            self.shard.index,
            self.shard.count,
            self.range.start,
            self.range.end,
        ] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for s in [&self.beatnote_version, &self.adapter] {
            b.extend_from_slice(&(s.len() as u32).to_le_bytes());
            b.extend_from_slice(s.as_bytes());
        }
        for p in &self.pixels {
            for w in pixel_words(p) {
                b.extend_from_slice(&w.to_le_bytes());
            }
        }
        let mut h = Fnv::new();
        h.bytes(&b);
        b.extend_from_slice(&h.0.to_le_bytes());
        b
    }

    /// Parses a part file's bytes; the error says what is wrong (not the path).
    pub fn from_bytes(b: &[u8]) -> Result<Part, String> {
        if b.len() < PART_MAGIC.len() || &b[..PART_MAGIC.len()] != PART_MAGIC {
            return Err(
                "not a beatnote part file (they are written by `beatnote render --shard I/N`)"
                    .into(),
            );
        }
        let mut r = Reader(&b[PART_MAGIC.len()..]);
        let version = r.u32()?;
        if version != PART_FORMAT_VERSION {
            return Err(format!(
                "part file format version {version}; this beatnote ({}) reads version {PART_FORMAT_VERSION}: \
                 render every part and merge with the same beatnote",
                env!("CARGO_PKG_VERSION")
            ));
        }
        let record = r.u32()?;
        if record != RECORD_BYTES {
            return Err(format!(
                "{record}-byte pixel records; this beatnote reads {RECORD_BYTES}-byte records"
            ));
        }
        let fingerprint = r.u64()?;
        let seed = r.u64()?;
        let spp = r.u32()?;
        let width = r.u32()?;
        let height = r.u32()?;
        let index = r.u32()?;
        let count = r.u32()?;
        let start = r.u32()?;
        let end = r.u32()?;
        let beatnote_version = r.string()?;
        let adapter = r.string()?;
        let total = width as u64 * height as u64;
        if count == 0 || index >= count || start > end || end as u64 > total {
            return Err(format!(
                "inconsistent header: shard {index}/{count}, pixels {start}..{end} of a {width}x{height} image"
            ));
        }
        let n = (end - start) as usize;
        let records = r.take(n * RECORD_BYTES as usize)?;
        let body_len = b.len() - r.0.len();
        let stored = r.u64()?;
        if !r.0.is_empty() {
            return Err(format!(
                "{} unexpected bytes after the end of the part",
                r.0.len()
            ));
        }
        let mut h = Fnv::new();
        h.bytes(&b[..body_len]);
        if h.0 != stored {
            return Err("checksum mismatch: the file is corrupt".into());
        }
        let pixels = records
            .chunks_exact(RECORD_BYTES as usize)
            .map(|c| {
                let mut w = [0u32; 8];
                for (i, x) in w.iter_mut().enumerate() {
                    *x = u32::from_le_bytes(c[4 * i..4 * i + 4].try_into().unwrap());
                }
                pixel_from_words(w)
            })
            .collect();
        Ok(Part {
            fingerprint,
            seed,
            spp,
            width,
            height,
            shard: Shard { index, count },
            range: start..end,
            beatnote_version,
            adapter,
            pixels,
        })
    }

    /// Writes the part atomically (temporary file, fsync, rename).
    pub fn write(&self, path: &Path) -> Result<()> {
        let bytes = self.to_bytes();
        beatnote_output::write_atomic(path, |w| w.write_all(&bytes))?;
        Ok(())
    }

    /// Reads and checks one part file; errors name the file.
    pub fn read(path: &Path) -> Result<Part> {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        Part::from_bytes(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    }
}

/// What a merge produced.
pub struct MergeReport {
    pub scene: Scene,
    pub shards: u32,
    pub valid: Vec<bool>,
    pub exr_path: PathBuf,
    pub png_path: PathBuf,
    pub overflow_samples: u64,
    /// Parts rendered on different adapters (the merge is still exact per pixel, but
    /// different GPUs or drivers can round differently from one another).
    pub adapters: Vec<String>,
    pub seconds: f64,
}

impl MergeReport {
    pub fn summary(&self) -> String {
        let cam = &self.scene.camera;
        let valid = count_valid(&self.valid);
        format!(
            "merged {} part(s): {}x{} px × {} spp, seed {}, in {:.2}s; {valid}/{} px valid; wrote {} and {}",
            self.shards,
            cam.width_px,
            cam.height_px,
            cam.spp,
            self.scene.seed,
            self.seconds,
            self.valid.len(),
            self.exr_path.display(),
            self.png_path.display()
        )
    }

    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.adapters.len() > 1 {
            w.push(format!(
                "the parts were rendered on {} different adapters ({}); each pixel is as its adapter \
                 rendered it, but the image may differ in the last bits from a render on one adapter",
                self.adapters.len(),
                self.adapters.join("; ")
            ));
        }
        if self.overflow_samples > 0 {
            w.push(format!(
                "{} sample paths fell past the last histogram bin (kept in the overflow bin at their mean path); \
                 raise film.temporal_bins or film.bin_width_opl_m to resolve them",
                self.overflow_samples
            ));
        }
        w
    }
}

/// Joins the parts of a sharded render of `scene_path` and writes the EXR and PNG that
/// the unsharded render writes (byte-identical). `out` is the EXR path (the PNG goes
/// next to it, same stem); by default `<name>.exr` in the first part's directory, which
/// is where `beatnote render SCENE --out DIR` would have written it.
///
/// Every part must come from the same scene (fingerprint), seed, spp, image size and
/// shard count, and every shard 0..N must be there exactly once.
pub fn merge_parts(
    scene_path: &Path,
    parts: &[PathBuf],
    out: Option<&Path>,
) -> Result<MergeReport> {
    let start = Instant::now();
    let Some(first_path) = parts.first() else {
        bail!("no part files given: pass every <name>.part-I-of-N.bin of the render");
    };
    let loaded: Vec<Part> = parts.iter().map(|p| Part::read(p)).collect::<Result<_>>()?;
    let first = &loaded[0];
    check_same_render(parts, &loaded)?;
    let mut scene = scene_of_parts(scene_path, first_path, first)?;
    let by_index = index_shards(parts, &loaded)?;
    check_none_missing(&by_index, first_path, first.shard.count, &scene)?;
    let pixels = join_pixels(&loaded, &by_index, first.width * first.height);
    let (exr_path, png_path) = merged_paths(out, first_path, &scene);
    if let Some(dir) = exr_path.parent() {
        scene.output.directory = dir.to_path_buf();
    }
    let valid = validity(&pixels, scene.sensor.amplitude_floor);
    write_depth_outputs(
        &scene,
        first.width,
        first.height,
        &pixels,
        &valid,
        &exr_path,
        &png_path,
    )?;
    Ok(MergeReport {
        shards: first.shard.count,
        valid,
        exr_path,
        png_path,
        overflow_samples: pixels.iter().map(|p| p.overflow_samples as u64).sum(),
        adapters: distinct_adapters(&loaded),
        scene,
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn display(p: &Path) -> String {
    p.display().to_string()
}

/// Every part after the first agrees with the first on seed, spp, resolution, shard
/// count, beatnote version and scene fingerprint; the error names both files.
fn check_same_render(parts: &[PathBuf], loaded: &[Part]) -> Result<()> {
    let (first_path, first) = (&parts[0], &loaded[0]);
    let d = display;
    for (path, part) in parts.iter().zip(loaded).skip(1) {
        let mismatch = |what: &str, a: String, b: String| {
            anyhow::anyhow!(
                "{} has {what} {b} but {} has {what} {a}: the parts come from different renders",
                d(path),
                d(first_path)
            )
        };
        if part.seed != first.seed {
            return Err(mismatch(
                "seed",
                first.seed.to_string(),
                part.seed.to_string(),
            ));
        }
        if part.spp != first.spp {
            return Err(mismatch("spp", first.spp.to_string(), part.spp.to_string()));
        }
        if (part.width, part.height) != (first.width, first.height) {
            return Err(mismatch(
                "resolution",
                format!("{}x{}", first.width, first.height),
                format!("{}x{}", part.width, part.height),
            ));
        }
        if part.shard.count != first.shard.count {
            return Err(mismatch(
                "shard count",
                format!("{} (shard {})", first.shard.count, first.shard),
                format!("{} (shard {})", part.shard.count, part.shard),
            ));
        }
        if part.beatnote_version != first.beatnote_version {
            return Err(mismatch(
                "beatnote version",
                first.beatnote_version.clone(),
                part.beatnote_version.clone(),
            ));
        }
        if part.fingerprint != first.fingerprint {
            bail!(
                "{} and {} were rendered from different scenes (same seed and spp, but the scene file, \
                 a mesh or a material differs)",
                d(path),
                d(first_path)
            );
        }
    }
    Ok(())
}

/// The scene file as the parts were rendered from it (their seed and spp applied),
/// checked against the first part's resolution and fingerprint.
fn scene_of_parts(scene_path: &Path, first_path: &Path, first: &Part) -> Result<Scene> {
    let d = display;
    let mut scene = beatnote_scene::load_scene(scene_path)?;
    scene.seed = first.seed;
    scene.camera.spp = first.spp;
    if (scene.camera.width_px, scene.camera.height_px) != (first.width, first.height) {
        bail!(
            "{} is a {}x{} render but {} is {}x{}: pass the scene file the parts were rendered from",
            d(first_path),
            first.width,
            first.height,
            d(scene_path),
            scene.camera.width_px,
            scene.camera.height_px
        );
    }
    if scene_fingerprint(&scene) != first.fingerprint {
        bail!(
            "{} was not rendered from {} as it is now (with seed {} and spp {}): the scene file, a mesh or a \
             material differs. Merge with the scene file the parts were rendered from",
            d(first_path),
            d(scene_path),
            first.seed,
            first.spp
        );
    }
    Ok(scene)
}

/// Shard index → position in `loaded`, after checking that each part covers its
/// shard's pixels and that no shard is given twice.
fn index_shards(parts: &[PathBuf], loaded: &[Part]) -> Result<BTreeMap<u32, usize>> {
    let first = &loaded[0];
    let d = display;
    let total = first.width * first.height;
    let mut by_index: BTreeMap<u32, usize> = BTreeMap::new();
    for (i, (path, part)) in parts.iter().zip(loaded).enumerate() {
        let expected = part.shard.range(total);
        if part.range != expected || part.pixels.len() != expected.len() {
            bail!(
                "{} covers pixels {}..{}, but shard {} of a {}x{} image is pixels {}..{}",
                d(path),
                part.range.start,
                part.range.end,
                part.shard,
                first.width,
                first.height,
                expected.start,
                expected.end
            );
        }
        if let Some(&j) = by_index.get(&part.shard.index) {
            bail!(
                "{} and {} are both shard {}: pass each part once",
                d(&parts[j]),
                d(path),
                part.shard
            );
        }
        by_index.insert(part.shard.index, i);
    }
    Ok(by_index)
}

/// Every shard `0..n` is in `by_index`; else the error lists the missing ones and the
/// files they would be (next to the first part).
fn check_none_missing(
    by_index: &BTreeMap<u32, usize>,
    first_path: &Path,
    n: u32,
    scene: &Scene,
) -> Result<()> {
    let missing: Vec<u32> = (0..n).filter(|i| !by_index.contains_key(i)).collect();
    if missing.is_empty() {
        return Ok(());
    }
    let dir = first_path.parent().unwrap_or(Path::new(""));
    let names: Vec<String> = missing
        .iter()
        .take(4)
        .map(|&index| display(&dir.join(Shard { index, count: n }.file_name(&scene.output.name))))
        .collect();
    bail!(
        "missing {} of {n} shard(s): {} (e.g. {}{}); render them with --shard I/{n}",
        missing.len(),
        missing
            .iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        names.join(", "),
        if missing.len() > names.len() {
            ", …"
        } else {
            ""
        }
    );
}

/// The image's pixels: the parts' pixels in shard order.
fn join_pixels(loaded: &[Part], by_index: &BTreeMap<u32, usize>, total: u32) -> Vec<DecodedPixel> {
    let mut pixels = Vec::with_capacity(total as usize);
    for &i in by_index.values() {
        pixels.extend_from_slice(&loaded[i].pixels);
    }
    pixels
}

/// The adapters that rendered the parts, each once, in the order of the parts.
fn distinct_adapters(loaded: &[Part]) -> Vec<String> {
    let mut adapters: Vec<String> = Vec::new();
    for p in loaded {
        if !adapters.contains(&p.adapter) {
            adapters.push(p.adapter.clone());
        }
    }
    adapters
}

/// The EXR (`out`, else `<name>.exr` next to the first part) and the PNG beside it.
fn merged_paths(out: Option<&Path>, first_path: &Path, scene: &Scene) -> (PathBuf, PathBuf) {
    let exr_path = match out {
        Some(o) => o.to_path_buf(),
        None => first_path
            .parent()
            .unwrap_or(Path::new(""))
            .join(format!("{}.exr", scene.output.name)),
    };
    let png_path = exr_path.with_extension("png");
    (exr_path, png_path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_specs_parse_and_explain_mistakes() {
        assert_eq!("3/8".parse::<Shard>(), Ok(Shard { index: 3, count: 8 }));
        assert_eq!(" 0 / 1 ".parse::<Shard>(), Ok(Shard { index: 0, count: 1 }));
        let err = |s: &str| s.parse::<Shard>().unwrap_err();
        assert!(err("/8").contains("SLURM_ARRAY_TASK_ID"), "{}", err("/8"));
        assert!(err("8/8").contains("0-based"), "{}", err("8/8"));
        assert!(err("1/0").contains("at least 1"), "{}", err("1/0"));
        assert!(err("x/8").contains("not a whole number"), "{}", err("x/8"));
        assert!(err("3").contains("expected I/N"), "{}", err("3"));
    }

    #[test]
    fn shard_ranges_tile_the_image_in_balanced_pieces() {
        for total in [1u32, 7, 19200, 1728, u32::MAX] {
            for count in [1u32, 2, 3, 7, 8, 64] {
                let mut next = 0;
                for index in 0..count {
                    let r = Shard { index, count }.range(total);
                    assert_eq!(r.start, next);
                    let len = r.end - r.start;
                    assert!(len == total / count || len == total / count + 1);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
    }

    fn part() -> Part {
        Part {
            fingerprint: 0x1234_5678_9abc_def0,
            seed: 7,
            spp: 3,
            width: 4,
            height: 3,
            shard: Shard { index: 1, count: 2 },
            range: 6..12,
            beatnote_version: "0.1.0".into(),
            adapter: "llvmpipe (Vulkan, Cpu)".into(),
            pixels: (0..6)
                .map(|i| DecodedPixel {
                    depth_m: i as f32 * 0.5,
                    path_m: -1.25,
                    phase_cycles: f32::from_bits(0x3e80_0001),
                    wraps: -3,
                    amplitude: 1e-9,
                    truth_depth_m: -1.0,
                    flags: 5,
                    overflow_samples: i,
                })
                .collect(),
        }
    }

    #[test]
    fn part_files_round_trip_and_reject_damage() {
        let p = part();
        let bytes = p.to_bytes();
        assert_eq!(bytes.len(), 60 + 4 + 5 + 4 + 22 + 6 * 32 + 8);
        assert_eq!(Part::from_bytes(&bytes).unwrap(), p);
        let e = Part::from_bytes(&bytes[..bytes.len() - 9]).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        let mut bad = bytes.clone();
        bad[100] ^= 1;
        assert!(Part::from_bytes(&bad).unwrap_err().contains("checksum"));
        let mut v2 = bytes.clone();
        v2[8] = 2;
        assert!(Part::from_bytes(&v2).unwrap_err().contains("version 2"));
        assert!(
            Part::from_bytes(b"P1\n4 4\n")
                .unwrap_err()
                .contains("not a beatnote part")
        );
        let mut extra = bytes;
        extra.push(0);
        assert!(
            Part::from_bytes(&extra)
                .unwrap_err()
                .contains("unexpected bytes")
        );
    }
}
