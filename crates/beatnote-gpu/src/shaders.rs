//! The WGSL stages, assembled from `shaders/` (shared modules prepended to each stage
//! file) and validated by naga with errors printed against the assembled source.

/// One compute stage: its name and the files it is assembled from, in order.
#[derive(Debug, Clone, Copy)]
pub struct StageSource {
    pub name: &'static str,
    pub parts: &'static [(&'static str, &'static str)],
}

macro_rules! part {
    ($path:literal) => {
        (
            $path,
            include_str!(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../shaders/",
                $path
            )),
        )
    };
}

pub const TRACE: StageSource = StageSource {
    name: "trace",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/geometry.wgsl"),
        part!("shared/sampling.wgsl"),
        part!("trace.wgsl"),
    ],
};

pub const MODULATE: StageSource = StageSource {
    name: "modulate",
    parts: &[part!("shared/phase.wgsl"), part!("modulate.wgsl")],
};

pub const DECODE: StageSource = StageSource {
    name: "decode",
    parts: &[part!("shared/phase.wgsl"), part!("decode.wgsl")],
};

/// Test-only stage: closest hit of arbitrary rays, to check traversal against obvhs.
pub const TRAVERSE_TEST: StageSource = StageSource {
    name: "traverse_test",
    parts: &[part!("shared/geometry.wgsl"), part!("traverse_test.wgsl")],
};

/// Test-only stage: BSDF direction sampling on the GPU, for the χ² tests.
pub const SAMPLING_TEST: StageSource = StageSource {
    name: "sampling_test",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/sampling.wgsl"),
        part!("sampling_test.wgsl"),
    ],
};

pub const NOISE: StageSource = StageSource {
    name: "noise",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/phase.wgsl"),
        part!("noise.wgsl"),
    ],
};

pub const ALL: &[StageSource] = &[TRACE, MODULATE, NOISE, DECODE, TRAVERSE_TEST, SAMPLING_TEST];

impl StageSource {
    /// The stage's complete WGSL text.
    pub fn source(&self) -> String {
        let mut s = String::new();
        for (path, text) in self.parts {
            s.push_str(&format!("// ---- shaders/{path}\n"));
            s.push_str(text);
            s.push('\n');
        }
        s
    }

    /// Parses and validates with naga; the error names the shader file and line.
    pub fn validate(&self) -> Result<naga::Module, String> {
        let source = self.source();
        let module = naga::front::wgsl::parse_str(&source).map_err(|e| {
            format!(
                "{}: {}",
                self.name,
                e.emit_to_string_with_path(&source, self.name)
            )
        })?;
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .map_err(|e| {
            format!(
                "{}: {}",
                self.name,
                e.emit_to_string_with_path(&source, self.name)
            )
        })?;
        Ok(module)
    }
}
