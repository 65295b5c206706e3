//! `gyrowarp firmware-model`: the committed board model (firmware/boards/*/model.rs) is
//! the tool's output for the model.toml beside it, and the command behaves as every
//! writer of the tool does (no silent overwrite, errors that name the file).

use std::path::{Path, PathBuf};

use gyrowarp_sim::dataset::read_camera;
use gyrowarp_sim::export::firmware_model::{firmware_model_source, Sensor};

mod common;
use common::gyrowarp;

fn board_dir() -> PathBuf {
    firmware_dir().join("boards/speedybee-f405-v4")
}

fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware")
}

/// Every model the firmware includes: the board's, and the replayed log's camera.
#[test]
fn firmware_model_files_are_in_step() {
    for (dir, model) in [
        ("boards/speedybee-f405-v4", "model.toml"),
        ("replay/hover", "camera.toml"),
    ] {
        let path = firmware_dir().join(dir);
        let parsed = read_camera(&path.join(model)).unwrap();
        let want = firmware_model_source(&parsed, model, &Sensor::default())
            .unwrap()
            .source;
        let have = std::fs::read_to_string(path.join("model.rs")).unwrap();
        assert!(
            have == want,
            "firmware/{dir}/model.rs is not the output for the {model} beside it; \
             regenerate it:\n    gyrowarp firmware-model firmware/{dir}/{model} --fps 30 \
             --out firmware/{dir}/model.rs --force"
        );
    }
}

#[test]
fn the_command_writes_once_and_refuses_to_overwrite() {
    let tmp = std::env::temp_dir().join(format!("gyrowarp-fwmodel-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let model = board_dir().join("model.toml");
    let out = tmp.join("model.rs");
    let _ = std::fs::remove_file(&out);
    let (m, o) = (model.to_str().unwrap(), out.to_str().unwrap());
    let (code, stdout, err) = gyrowarp(&["firmware-model", m]);
    assert_eq!(code, 0);
    // The id on stderr is the one in the header, which the board logs.
    let id = err
        .trim()
        .strip_prefix("model id ")
        .unwrap_or_else(|| panic!("{err}"));
    assert!(stdout.contains(&format!("// Model id {id} ")), "{stdout}");
    assert_eq!(
        stdout,
        std::fs::read_to_string(board_dir().join("model.rs")).unwrap()
    );
    assert_eq!(gyrowarp(&["firmware-model", m, "--out", o]).0, 0);
    let (code, _, err) = gyrowarp(&["firmware-model", m, "--out", o]);
    assert_ne!(code, 0);
    assert!(err.contains("exists already; pass --force"), "{err}");
    assert_eq!(gyrowarp(&["firmware-model", m, "--out", o, "--force"]).0, 0);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), stdout);

    // A model the core refuses, and a model with a typo: both name the file.
    let bad = tmp.join("bad.toml");
    std::fs::write(
        &bad,
        "width = 640\nheight = 480\nfx = 500.0\nfy = 500.0\ncx = 319.5\ncy = 239.5\n\
         readout_time = 0.01\ngyro_scale = [-1.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let (code, _, err) = gyrowarp(&["firmware-model", bad.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("bad.toml"), "{err}");
    std::fs::write(
        &bad,
        "width = 640\nheight = 480\nfx = 500.0\nfy = 500.0\ncx = 319.5\ncy = 239.5\n\
         readout_time = 0.01\ngyro_bais = [0.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let (code, _, err) = gyrowarp(&["firmware-model", bad.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("bad.toml:8"), "{err}");
    std::fs::remove_dir_all(&tmp).unwrap();
}
