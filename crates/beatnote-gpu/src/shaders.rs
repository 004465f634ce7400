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
    /// The stage includes shared/geometry.wgsl, so it needs a `traverse_baked`:
    /// shared/baked_none.wgsl, or the scene's baked triangles
    /// ([`crate::geometry::baked_traversal_wgsl`]), is appended; and a `traverse_wide`:
    /// shared/wide.wgsl (the GPU strategy's build) or shared/wide_none.wgsl.
    pub traverses: bool,
    /// The stage can trace camera rays against candidate lists: shared/lists.wgsl
    /// ([`Build::CameraLists`]) or shared/lists_none.wgsl is appended.
    pub camera_lists: bool,
}

/// What a traversing stage's build carries besides the BVH2 records.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Build {
    /// The CPU-adapter strategy's: the records only.
    #[default]
    Records,
    /// The CPU-adapter strategy's trace stage with camera-ray candidate lists
    /// ([`crate::camera_lists`], shared/lists.wgsl) of at most `capacity` candidates.
    CameraLists { capacity: u32 },
    /// The GPU strategy's: the wide-BVH traversal (shared/wide.wgsl).
    Wide,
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
const BAKED_NONE: (&str, &str) = part!("shared/baked_none.wgsl");
const WIDE: (&str, &str) = part!("shared/wide.wgsl");
const WIDE_NONE: (&str, &str) = part!("shared/wide_none.wgsl");
const LISTS: (&str, &str) = part!("shared/lists.wgsl");
const LISTS_NONE: (&str, &str) = part!("shared/lists_none.wgsl");
/// The line of shared/lists.wgsl that [`Build::CameraLists`] rewrites with its capacity.
const LISTS_CAPACITY_LINE: &str = "const LIST_CAPACITY: u32 = 128u;";

pub const TRACE: StageSource = StageSource {
    name: "trace",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/geometry.wgsl"),
        part!("shared/sampling.wgsl"),
        part!("shared/phase.wgsl"),
        part!("shared/pixel.wgsl"),
        part!("trace.wgsl"),
        part!("trace/bindings.wgsl"),
        part!("trace/accumulate.wgsl"),
        part!("trace/lights.wgsl"),
    ],
    uses_lanes: true,
    traverses: true,
    camera_lists: true,
};

pub const MODULATE: StageSource = StageSource {
    name: "modulate",
    parts: &[
        part!("shared/phase.wgsl"),
        part!("shared/pixel.wgsl"),
        part!("modulate.wgsl"),
    ],
    uses_lanes: false,
    traverses: false,
    camera_lists: false,
};

pub const DECODE: StageSource = StageSource {
    name: "decode",
    parts: &[
        part!("shared/phase.wgsl"),
        part!("shared/pixel.wgsl"),
        part!("decode.wgsl"),
    ],
    uses_lanes: false,
    traverses: false,
    camera_lists: false,
};

/// Test-only stage: closest hit of arbitrary rays, to check traversal against obvhs.
pub const TRAVERSE_TEST: StageSource = StageSource {
    name: "traverse_test",
    parts: &[part!("shared/geometry.wgsl"), part!("traverse_test.wgsl")],
    uses_lanes: true,
    traverses: true,
    camera_lists: false,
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
    traverses: false,
    camera_lists: false,
};

pub const NOISE: StageSource = StageSource {
    name: "noise",
    parts: &[
        part!("shared/random.wgsl"),
        part!("shared/phase.wgsl"),
        part!("shared/pixel.wgsl"),
        part!("noise.wgsl"),
    ],
    uses_lanes: false,
    traverses: false,
    camera_lists: false,
};

pub const ALL: &[StageSource] = &[TRACE, MODULATE, NOISE, DECODE, TRAVERSE_TEST, SAMPLING_TEST];

impl StageSource {
    /// The stage's complete WGSL text, built with `lanes`, with no triangles baked in,
    /// for the CPU-adapter strategy.
    pub fn source_for(&self, lanes: Lanes) -> String {
        self.source_with(lanes, None, Build::Records)
    }

    /// The stage's complete WGSL text, built with `lanes`; a stage that traverses gets
    /// `baked` (the generated `traverse_baked`), or shared/baked_none.wgsl for None, and
    /// what `build` adds (the wide-BVH traversal, camera lists).
    pub fn source_with(&self, lanes: Lanes, baked: Option<&str>, build: Build) -> String {
        let mut s = String::new();
        let lane_part = match lanes {
            Lanes::Single => LANES_SINGLE,
            Lanes::Subgroup { .. } => LANES_SUBGROUP,
        };
        let baked_part = match baked {
            Some(text) => ("<generated by geometry::baked_traversal_wgsl>", text),
            None => BAKED_NONE,
        };
        let wide_part = if build == Build::Wide {
            &WIDE
        } else {
            &WIDE_NONE
        };
        let lists_text;
        let lists_part = match build {
            Build::CameraLists { capacity } => {
                lists_text = LISTS.1.replace(
                    LISTS_CAPACITY_LINE,
                    &format!("const LIST_CAPACITY: u32 = {capacity}u;"),
                );
                (LISTS.0, lists_text.as_str())
            }
            _ => LISTS_NONE,
        };
        let parts = self
            .parts
            .iter()
            .chain(self.traverses.then_some(&baked_part))
            .chain(self.traverses.then_some(wide_part))
            .chain(self.camera_lists.then_some(&lists_part))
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
        self.validate_with(lanes, None, Build::Records)
    }

    /// The same for the text with `baked` triangles and `build` ([`Self::source_with`]).
    pub fn validate_with(
        &self,
        lanes: Lanes,
        baked: Option<&str>,
        build: Build,
    ) -> Result<naga::Module, String> {
        self.validated_with(lanes, baked, build)
            .map(|(module, _)| module)
    }

    /// The same, with the module's validation info.
    pub fn validated_with(
        &self,
        lanes: Lanes,
        baked: Option<&str>,
        build: Build,
    ) -> Result<(naga::Module, naga::valid::ModuleInfo), String> {
        let source = self.source_with(lanes, baked, build);
        let module = naga::front::wgsl::parse_str(&source).map_err(|e| {
            format!(
                "{}: {}",
                self.name,
                e.emit_to_string_with_path(&source, self.name)
            )
        })?;
        let mut validator = validator_for(lanes);
        let info = validator.validate(&module).map_err(|e| {
            format!(
                "{}: {}",
                self.name,
                e.emit_to_string_with_path(&source, self.name)
            )
        })?;
        Ok((module, info))
    }

    /// Validates every variant; returns the one-lane module.
    pub fn validate(&self) -> Result<naga::Module, String> {
        if self.uses_lanes {
            self.validate_for(Lanes::Subgroup { eight: true })?;
        }
        if self.traverses {
            self.validate_with(Lanes::Single, None, Build::Wide)?;
        }
        if self.camera_lists {
            let capacity = crate::camera_lists::MAX_LIST_CAPACITY as u32;
            self.validate_with(
                Lanes::Subgroup { eight: true },
                None,
                Build::CameraLists { capacity },
            )?;
        }
        self.validate_for(Lanes::Single)
    }
}

/// naga's validator for a stage built for `lanes` (subgroup operations where they run).
pub fn validator_for(lanes: Lanes) -> naga::valid::Validator {
    match lanes {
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
    }
}
