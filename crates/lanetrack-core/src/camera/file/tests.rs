use super::*;

const OPENCV_YAML: &str = r#"%YAML:1.0
---
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.1565e+03, 0., 6.713e+02, 0.,
       1.1513e+03, 3.892e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -2.47e-01, -2.5e-02, -7.0e-04, 1.0e-04,
       1.1e-02 ]
"#;

const OPENCV_XML: &str = r#"<?xml version="1.0"?>
<opencv_storage>
<image_width>1280</image_width>
<image_height>720</image_height>
<!-- intrinsics -->
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    1.1565e+03 0. 6.713e+02 0. 1.1513e+03 3.892e+02 0. 0. 1.</data></camera_matrix>
<dist_coeffs type_id="opencv-matrix">
  <rows>5</rows>
  <cols>1</cols>
  <dt>d</dt>
  <data>
    -2.47e-01 -2.5e-02 -7.0e-04 1.0e-04 1.1e-02</data></dist_coeffs>
</opencv_storage>
"#;

const ROS_YAML: &str = r#"image_width: 1280
image_height: 720
camera_name: dashcam  # a comment
camera_matrix:
  rows: 3
  cols: 3
  data: [1156.5, 0, 671.3, 0, 1151.3, 389.2, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.247, -0.025, -0.0007, 0.0001, 0.011]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
"#;

fn check(c: CameraModel) {
    assert_eq!((c.image_width, c.image_height), (1280, 720));
    assert!((c.fx - 1156.5).abs() < 1e-9 && (c.fy - 1151.3).abs() < 1e-9);
    assert!((c.cx - 671.3).abs() < 1e-9 && (c.cy - 389.2).abs() < 1e-9);
    assert!((c.k1 + 0.247).abs() < 1e-12 && (c.k3 - 0.011).abs() < 1e-12);
    assert!((c.p1 + 0.0007).abs() < 1e-12 && (c.p2 - 0.0001).abs() < 1e-12);
}

#[test]
fn reads_opencv_yaml() {
    check(parse_camera_text(Path::new("c.yaml"), OPENCV_YAML).unwrap());
}

#[test]
fn reads_opencv_xml() {
    check(parse_camera_text(Path::new("c.xml"), OPENCV_XML).unwrap());
}

#[test]
fn reads_ros_camera_info() {
    check(parse_camera_text(Path::new("c.yaml"), ROS_YAML).unwrap());
}

#[test]
fn toml_round_trips() {
    let c = parse_camera_text(Path::new("c.yaml"), ROS_YAML).unwrap();
    let f = CameraFile {
        version: CAMERA_FILE_VERSION,
        camera: c,
        rms_px: Some(0.5),
        board_cols: Some(9),
        board_rows: Some(6),
        square_mm: Some(25.0),
        images_used: vec!["a.jpg".into()],
    };
    let text = f.to_toml();
    let back: CameraFile = toml::from_str(&text).unwrap();
    assert_eq!(back, f);
    check(parse_camera_text(Path::new("c.toml"), &text).unwrap());
}

#[test]
fn missing_and_malformed_keys_are_named() {
    let no_dist = ROS_YAML.replace("distortion_coefficients:", "other:");
    let e = parse_camera_text(Path::new("c.yaml"), &no_dist)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.yaml") && e.contains("distortion_coefficients"),
        "{e}"
    );
    let short = OPENCV_YAML.replace("0., 0., 1. ]", "0., 0. ]");
    let e = parse_camera_text(Path::new("c.yaml"), &short)
        .unwrap_err()
        .to_string();
    assert!(e.contains("camera_matrix") && e.contains("3x3"), "{e}");
    let nan = ROS_YAML.replace("1156.5", "abc");
    let e = parse_camera_text(Path::new("c.yaml"), &nan)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`abc` is not a number"), "{e}");
    let model = ROS_YAML.replace("plumb_bob", "equidistant");
    let e = parse_camera_text(Path::new("c.yaml"), &model)
        .unwrap_err()
        .to_string();
    assert!(e.contains("equidistant"), "{e}");
    let xml = OPENCV_XML.replace("</camera_matrix>", "");
    let e = parse_camera_text(Path::new("c.xml"), &xml)
        .unwrap_err()
        .to_string();
    assert!(e.contains("c.xml") && e.contains("line"), "{e}");
    // The message names the element left open.
    assert!(e.contains("camera_matrix"), "{e}");
    let e = parse_camera_text(Path::new("c.xml"), "<?xml version=\"1.0\"?>\n<storage/>\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 2") && e.contains("<storage>") && e.contains("<opencv_storage>"),
        "{e}"
    );
    // Comments and entities are XML, not errors.
    let commented = OPENCV_XML.replace(
        "<image_width>",
        "<!-- from calibrateCamera &amp; co --><image_width>",
    );
    check(parse_camera_text(Path::new("c.xml"), &commented).unwrap());
    let e = parse_camera_text(Path::new("c.toml"), "version = 2\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("version 2"), "{e}");
    let e = parse_camera_text(Path::new("c.toml"), "version = 1\nfx = 3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("c.toml") && e.contains("missing field"), "{e}");
}

/// Issue 19: a type error named no key ("line 1, column 1") and unknown keys were accepted.
#[test]
fn toml_type_errors_and_unknown_keys_name_the_key() {
    let good =
        CameraFile::from_model(parse_camera_text(Path::new("c.yaml"), ROS_YAML).unwrap()).to_toml();
    let typed = good.replace("fx = 1156.5", "fx = \"1156.5\"");
    assert_ne!(typed, good, "test input");
    let e = parse_camera_text(Path::new("c.toml"), &typed)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("c.toml") && e.contains("`fx`") && e.contains("expected a number"),
        "{e}"
    );
    let e = parse_camera_text(Path::new("c.toml"), &format!("{good}foo_bar = 1\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`foo_bar`") && e.contains("unknown key"), "{e}");
    let e = parse_camera_text(
        Path::new("c.toml"),
        &good.replace("image_width = ", "image_width = -"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`image_width`") && e.contains("whole number"),
        "{e}"
    );
}

#[test]
fn write_atomically_leaves_only_the_target_and_nothing_on_failure() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("cam.toml");
    write_atomically(&target, b"one").unwrap();
    write_atomically(&target, b"two").unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), b"two");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["cam.toml"], "temporary files left behind");
    let missing = dir.path().join("no-such-dir").join("cam.toml");
    let e = write_atomically(&missing, b"x").unwrap_err();
    assert!(
        matches!(e, CameraError::Write { ref path, .. } if *path == missing),
        "{e}"
    );
    assert!(!missing.exists());
}
