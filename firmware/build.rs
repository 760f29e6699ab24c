//! Picks the board from the build target (`cfg(part)` and its memory layout on the linker's
//! path as `memory.x`) and turns `data/experiment1_measured.csv` (the host simulator's
//! measured poses) into a table of `f32` the firmware embeds.
use std::fmt::Write as _;
use std::path::PathBuf;

/// The part each target is built for: the Cortex-M3 without FPU, the Cortex-M4F with one.
const PARTS: [(&str, &str); 2] = [
    ("thumbv7m-none-eabi", "lm3s6965"),
    ("thumbv7em-none-eabihf", "stm32f405"),
];

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    let target = std::env::var("TARGET").expect("TARGET");
    let Some((_, part)) = PARTS.iter().find(|(t, _)| *t == target) else {
        panic!(
            "the firmware builds for thumbv7m-none-eabi (board m3) or thumbv7em-none-eabihf (board m4f), not {target}"
        );
    };
    println!("cargo::rustc-check-cfg=cfg(part, values(\"lm3s6965\", \"stm32f405\"))");
    println!("cargo::rustc-cfg=part=\"{part}\"");
    let layout = format!("memory/{part}.x");
    std::fs::copy(&layout, out.join("memory.x")).expect("copy the memory layout");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed={layout}");
    println!("cargo:rerun-if-changed=data/experiment1_measured.csv");
    let csv = std::fs::read_to_string("data/experiment1_measured.csv").expect("the poses table");
    let mut rows = String::new();
    let mut n = 0;
    for line in csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('k'))
    {
        let v: Vec<f64> = line
            .split(',')
            .skip(1)
            .map(|x| x.parse().expect("a number"))
            .collect();
        assert_eq!(v.len(), 6, "six values a row: {line}");
        write!(rows, "[").unwrap();
        for x in v {
            write!(rows, "{:?}_f32,", x as f32).unwrap();
        }
        writeln!(rows, "],").unwrap();
        n += 1;
    }
    let src = format!(
        "/// Measured poses `[x_L, y_L, θ_L, x_F, y_F, θ_F]` of experiment 1, one row a sample.\npub static POSES: [[f32; 6]; {n}] = [\n{rows}];\n"
    );
    std::fs::write(out.join("poses.rs"), src).expect("write poses.rs");
}
