//! EXR round trips and the on-disk format.

use beatnote_output::{ExrImage, OutputError, read_exr, write_exr};
use exr::compression::Compression;
use exr::meta::MetaData;
use exr::meta::attribute::{AttributeValue, SampleType, Text};

const W: usize = 5;
const H: usize = 3;

/// 15 awkward values: signed zeros, subnormals, extremes, infinities, NaN
/// with a payload.
fn special_values() -> Vec<f32> {
    vec![
        0.0,
        -0.0,
        1.0,
        -1.5,
        f32::from_bits(1), // smallest subnormal
        -f32::from_bits(1),
        f32::MIN_POSITIVE,
        f32::EPSILON,
        1e-30,
        -1e30,
        f32::MAX,
        f32::MIN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::from_bits(0x7fc0_1234), // NaN with payload
    ]
}

fn sample_image() -> ExrImage {
    let ramp: Vec<f32> = (0..W * H).map(|i| 1998.5e-3 + i as f32 * 1.25e-4).collect();
    let row_col: Vec<f32> = (0..W * H)
        .map(|i| -((i / W) as f32) * 1000.0 - (i % W) as f32 * 1e-7)
        .collect();
    // Deliberately not in EXR's sorted order.
    ExrImage::new(W, H)
        .with_channel("valid", special_values())
        .with_channel("Z", ramp)
        .with_channel("amplitude", row_col)
        .with_attribute("beatnote.scene", "scenes/corner.toml")
        .with_attribute("beatnote.units", "Z: m; amplitude: arbitrary")
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out/depth.exr");
    let image = sample_image();
    write_exr(&path, &image).unwrap();

    let back = read_exr(&path).unwrap();
    assert_eq!((back.width, back.height), (W, H));
    let names: Vec<&str> = back.channels.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["Z", "amplitude", "valid"],
        "channels come back sorted by name"
    );
    for (name, samples) in &image.channels {
        let read = back
            .channel(name)
            .unwrap_or_else(|| panic!("channel {name} missing"));
        assert_eq!(bits(read), bits(samples), "channel {name}");
    }
    assert_eq!(back.channel("missing"), None);
    assert_eq!(back.attributes, image.attributes);
    assert_eq!(back.attribute("beatnote.scene"), Some("scenes/corner.toml"));
}

#[test]
fn header_says_f32_zip_one_layer_with_attributes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("depth.exr");
    write_exr(&path, &sample_image()).unwrap();

    let meta = MetaData::read_from_file(&path, true).unwrap();
    assert_eq!(meta.headers.len(), 1, "one layer");
    let header = &meta.headers[0];
    assert_eq!(header.layer_size.width(), W);
    assert_eq!(header.layer_size.height(), H);
    assert_eq!(header.compression, Compression::ZIP16);
    assert_eq!(header.channels.list.len(), 3);
    for channel in &header.channels.list {
        assert_eq!(
            channel.sample_type,
            SampleType::F32,
            "channel {}",
            channel.name
        );
    }
    // All custom attributes travel sorted in one packed text attribute (exr writes
    // its attribute map in random order; one entry keeps the bytes deterministic).
    let packed = header.own_attributes.other.get(&Text::from("beatnote"));
    let Some(AttributeValue::Text(packed)) = packed else {
        panic!("no packed attribute: {packed:?}")
    };
    let packed = packed.to_string();
    assert!(
        packed.contains("beatnote.scene=scenes/corner.toml\n"),
        "{packed}"
    );
    assert!(packed.contains("beatnote.units="), "{packed}");
    assert_eq!(header.own_attributes.other.len(), 1);
}

#[test]
fn inconsistent_images_are_rejected_without_touching_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("depth.exr");
    std::fs::write(&path, b"previous").unwrap();

    let cases = [
        ExrImage::new(W, H).with_channel("Z", vec![0.0; W * H - 1]),
        ExrImage::new(W, H),
        ExrImage::new(0, H).with_channel("Z", vec![]),
        ExrImage::new(W, H)
            .with_channel("Z", vec![0.0; W * H])
            .with_channel("Z", vec![0.0; W * H]),
        ExrImage::new(W, H).with_channel("", vec![0.0; W * H]),
        ExrImage::new(W, H)
            .with_channel("Z", vec![0.0; W * H])
            .with_attribute("k", "\u{2603}"),
    ];
    for image in &cases {
        let err = write_exr(&path, image).unwrap_err();
        assert!(matches!(err, OutputError::InvalidInput { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(
            msg.starts_with(&format!("writing {}: ", path.display())),
            "{msg}"
        );
    }
    assert_eq!(std::fs::read(&path).unwrap(), b"previous");
}

#[test]
fn read_errors_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.exr");
    std::fs::write(&garbage, b"definitely not an EXR file").unwrap();
    for path in [garbage, dir.path().join("missing.exr")] {
        let err = read_exr(&path).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.starts_with(&format!("reading {}: ", path.display())),
            "{msg}"
        );
    }
}

#[test]
fn the_same_image_gives_the_same_bytes() {
    // Guards two causes seen in practice: exr's parallel chunk order and its HashMap
    // attribute order. Many attributes make the second one near-certain to show.
    let dir = tempfile::tempdir().unwrap();
    let mut image =
        ExrImage::new(64, 64).with_channel("Z", (0..64 * 64).map(|i| i as f32 * 0.37).collect());
    for k in 0..12 {
        image = image.with_attribute(format!("beatnote.k{k}"), format!("value {k}"));
    }
    let mut files = Vec::new();
    for name in ["a.exr", "b.exr", "c.exr"] {
        write_exr(dir.path().join(name), &image).unwrap();
        files.push(std::fs::read(dir.path().join(name)).unwrap());
    }
    assert!(files[0] == files[1] && files[1] == files[2]);
    assert_eq!(
        read_exr(dir.path().join("a.exr")).unwrap().attributes,
        image.attributes
    );
}
