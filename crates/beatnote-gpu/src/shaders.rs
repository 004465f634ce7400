//! The WGSL stages, assembled from `shaders/` (shared modules prepended to each stage
//! file) and validated by naga with errors printed against the assembled source.

/// One compute stage: its name and the files it is assembled from, in order.
#[derive(Debug, Clone, Copy)]
pub struct StageSource {
    pub name: &'static str,
    pub parts: &'static [(&'static str, &'static str)],
    /// The stage traces packets: shared/lanes.wgsl (subgroups) or lanes_single.wgsl is
    /// appended, and holds the entry point.
    pub uses_lanes: bool,
}

/// Which lane operations a stage is built with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lanes {
    /// One lane per packet: no subgroup operations (any adapter).
    Single,
    /// Subgroups of at least 8 lanes; `eight` when exactly 8 (lavapipe), where a
    /// reduction is cheaper as eight broadcasts.
    Subgroup { eight: bool },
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

const LANES_SUBGROUP: (&str, &str) = part!("shared/lanes.wgsl");
const LANES_SINGLE: (&str, &str) = part!("shared/lanes_single.wgsl");

pub const TRACE: StageSource = StageSource {
    name: "trace",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/geometry.wgsl"),
        part!("shared/sampling.wgsl"),
        part!("trace.wgsl"),
    ],
    uses_lanes: true,
};

pub const MODULATE: StageSource = StageSource {
    name: "modulate",
    parts: &[part!("shared/phase.wgsl"), part!("modulate.wgsl")],
    uses_lanes: false,
};

pub const DECODE: StageSource = StageSource {
    name: "decode",
    parts: &[part!("shared/phase.wgsl"), part!("decode.wgsl")],
    uses_lanes: false,
};

/// Test-only stage: closest hit of arbitrary rays, to check traversal against obvhs.
pub const TRAVERSE_TEST: StageSource = StageSource {
    name: "traverse_test",
    parts: &[part!("shared/geometry.wgsl"), part!("traverse_test.wgsl")],
    uses_lanes: true,
};

/// Test-only stage: BSDF direction sampling on the GPU, for the χ² tests.
pub const SAMPLING_TEST: StageSource = StageSource {
    name: "sampling_test",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/sampling.wgsl"),
        part!("sampling_test.wgsl"),
    ],
    uses_lanes: false,
};

pub const NOISE: StageSource = StageSource {
    name: "noise",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/phase.wgsl"),
        part!("noise.wgsl"),
    ],
    uses_lanes: false,
};

pub const ALL: &[StageSource] = &[TRACE, MODULATE, NOISE, DECODE, TRAVERSE_TEST, SAMPLING_TEST];

impl StageSource {
    /// The stage's complete WGSL text, built with `lanes`.
    pub fn source_for(&self, lanes: Lanes) -> String {
        let mut s = String::new();
        let lane_part = match lanes {
            Lanes::Single => LANES_SINGLE,
            Lanes::Subgroup { .. } => LANES_SUBGROUP,
        };
        let parts = self
            .parts
            .iter()
            .chain(self.uses_lanes.then_some(&lane_part));
        for (path, text) in parts {
            s.push_str(&format!("// ---- shaders/{path}\n"));
            s.push_str(text);
            s.push('\n');
        }
        s
    }

    /// The one-lane text (every adapter accepts it).
    pub fn source(&self) -> String {
        self.source_for(Lanes::Single)
    }

    /// Parses and validates the text for `lanes` with naga; the error names the shader
    /// file and line.
    pub fn validate_for(&self, lanes: Lanes) -> Result<naga::Module, String> {
        let source = self.source_for(lanes);
        let module = naga::front::wgsl::parse_str(&source).map_err(|e| {
            format!(
                "{}: {}",
                self.name,
                e.emit_to_string_with_path(&source, self.name)
            )
        })?;
        let mut validator = match lanes {
            Lanes::Single => naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            ),
            Lanes::Subgroup { .. } => {
                let mut v = naga::valid::Validator::new(
                    naga::valid::ValidationFlags::all(),
                    naga::valid::Capabilities::SUBGROUP,
                );
                v.subgroup_stages(naga::valid::ShaderStages::COMPUTE)
                    .subgroup_operations(naga::valid::SubgroupOperationSet::all());
                v
            }
        };
        validator.validate(&module).map_err(|e| {
            format!(
                "{}: {}",
                self.name,
                e.emit_to_string_with_path(&source, self.name)
            )
        })?;
        Ok(module)
    }

    /// Validates every variant; returns the one-lane module.
    pub fn validate(&self) -> Result<naga::Module, String> {
        if self.uses_lanes {
            self.validate_for(Lanes::Subgroup { eight: true })?;
        }
        self.validate_for(Lanes::Single)
    }
}
