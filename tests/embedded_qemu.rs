//! The firmware (firmware/) on QEMU's Cortex-M4F (f64 in software) and
//! Cortex-M7 (f64 in hardware) must end the standing start in exactly the
//! state that the host computes with the same code (`firmware/src/run.rs`)
//! and the same maths (the core's `libm-force`), bit for bit. Also: the
//! firmware's flash and peak stack stay within the budget of issue 5 and
//! match the tables in docs/embedded.md and the README (within 2%), and the
//! instructions per RK4 step on each machine are counted (QEMU
//! `-icount shift=0`), printed, and match docs/embedded.md and the README
//! (within 2%).
//!
//! Each firmware is built once per test run (release, into
//! firmware/target/<cpu>, cargo's cache makes a rebuild cheap).

#[path = "../firmware/src/run.rs"]
#[allow(dead_code)]
mod run;

use halfcar_suite::tools::{cargo, check, root, run_with_timeout};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

const TARGET: &str = "thumbv7em-none-eabihf";

#[derive(Clone, Copy, Debug)]
enum Cpu {
    /// mps2-an386: single-precision FPU, f64 in software.
    CortexM4,
    /// mps2-an500: double-precision FPU (built with target-cpu=cortex-m7).
    CortexM7,
}

impl Cpu {
    fn name(self) -> &'static str {
        match self {
            Cpu::CortexM4 => "cortex-m4",
            Cpu::CortexM7 => "cortex-m7",
        }
    }
    fn machine(self) -> &'static str {
        match self {
            Cpu::CortexM4 => "mps2-an386",
            Cpu::CortexM7 => "mps2-an500",
        }
    }
    fn rustflags(self) -> &'static str {
        match self {
            Cpu::CortexM4 => "",
            Cpu::CortexM7 => "-C target-cpu=cortex-m7",
        }
    }
}

/// What the firmware printed.
#[derive(Debug)]
struct Report {
    elf: PathBuf,
    fields: HashMap<String, String>,
}

impl Report {
    fn get(&self, key: &str) -> &str {
        self.fields
            .get(key)
            .unwrap_or_else(|| panic!("firmware printed no `{key}`: {:?}", self.fields))
    }
    fn hex(&self, key: &str) -> u64 {
        u64::from_str_radix(self.get(key), 16).unwrap_or_else(|e| panic!("`{key}`: {e}"))
    }
    fn number(&self, key: &str) -> u64 {
        self.get(key)
            .parse()
            .unwrap_or_else(|e| panic!("`{key}`: {e}"))
    }
}

/// Build the firmware for `cpu` and run it on QEMU (once per test run).
fn firmware(cpu: Cpu) -> &'static Report {
    static M4: OnceLock<Report> = OnceLock::new();
    static M7: OnceLock<Report> = OnceLock::new();
    let cell = match cpu {
        Cpu::CortexM4 => &M4,
        Cpu::CortexM7 => &M7,
    };
    cell.get_or_init(|| build_and_run(cpu))
}

fn build_and_run(cpu: Cpu) -> Report {
    let dir = root().join("firmware");
    let target_dir = dir.join("target").join(cpu.name());
    let build = run_with_timeout(
        cargo(&dir)
            .args(["build", "--release", "--target", TARGET])
            .env("CARGO_TARGET_DIR", &target_dir)
            .env("RUSTFLAGS", cpu.rustflags()),
        Duration::from_secs(900),
    );
    check(&format!("firmware build for {}", cpu.name()), &build);
    let elf = target_dir
        .join(TARGET)
        .join("release")
        .join("halfcar-firmware");
    let run = run_with_timeout(
        std::process::Command::new("qemu-system-arm")
            .args(["-machine", cpu.machine(), "-cpu", cpu.name()])
            // One instruction per ns of virtual time: SysTick counts instructions.
            .args(["-icount", "shift=0"])
            .args(["-semihosting-config", "enable=on,target=native"])
            .args([
                "-nographic",
                "-monitor",
                "none",
                "-serial",
                "none",
                "-kernel",
            ])
            .arg(&elf),
        Duration::from_secs(120),
    );
    check(&format!("firmware on QEMU {}", cpu.machine()), &run);
    let text = String::from_utf8_lossy(&run.stdout);
    eprintln!("--- {} on {}:\n{text}", cpu.name(), cpu.machine());
    let fields = text
        .lines()
        .filter_map(|line| line.split_once(' '))
        .map(|(k, v)| (k.to_string(), v.trim().to_string()))
        .collect();
    Report { elf, fields }
}

/// The host's run of the same code: final state and checksum.
fn host() -> &'static (halfcar_core::State, u64) {
    static HOST: OnceLock<(halfcar_core::State, u64)> = OnceLock::new();
    HOST.get_or_init(|| {
        let (model, start) = run::equilibrium().expect("equilibrium on the host");
        let state = run::standing_start(model, start, run::STEPS).expect("run on the host");
        (state, run::checksum(&state))
    })
}

fn assert_bit_identical(cpu: Cpu) {
    let report = firmware(cpu);
    let (state, checksum) = host();
    assert_eq!(report.number("steps"), u64::from(run::STEPS));
    let mut differ = Vec::new();
    for (i, v) in run::values(state).enumerate() {
        let target = report.hex(&format!("z{i}"));
        if target != v.to_bits() {
            differ.push(format!(
                "z{i}: target {} ({target:016x}) host {v:e} ({:016x})",
                f64::from_bits(target),
                v.to_bits()
            ));
        }
    }
    assert!(
        differ.is_empty(),
        "{} differs from the host:\n{}",
        cpu.name(),
        differ.join("\n")
    );
    assert_eq!(
        report.hex("checksum"),
        *checksum,
        "checksum printed by {}",
        cpu.name()
    );
}

/// The host's run of the faulted start.
fn host_faulted() -> &'static run::Faulted {
    static HOST: OnceLock<run::Faulted> = OnceLock::new();
    HOST.get_or_init(|| {
        let (model, start) = run::equilibrium().expect("equilibrium on the host");
        run::faulted_start(model, start, run::FAULTED_STEPS).expect("faulted run on the host")
    })
}

fn assert_faulted_bit_identical(cpu: Cpu) {
    let report = firmware(cpu);
    let host = host_faulted();
    assert_eq!(
        report.hex("faulted_checksum"),
        host.checksum,
        "the faulted outputs and active bits of every step on {} differ from the host's",
        cpu.name()
    );
    assert_eq!(report.hex("faulted_active"), host.active);
    assert!(report.number("stack_faulted") < 16 * 1024);
}

#[test]
fn host_faulted_run_has_its_faults_on_the_sensors_only() {
    // The faults act on what a controller sees, never on the car: the true
    // outputs after 1 s are the plain standing start's.
    let f = host_faulted();
    let (model, start) = run::equilibrium().unwrap();
    let mut sim = halfcar_core::Simulator::new(
        model,
        Default::default(),
        start,
        halfcar_core::Input::rear_torque(run::REAR_TORQUE),
    )
    .unwrap();
    use halfcar_core::Plant;
    for _ in 0..run::FAULTED_STEPS {
        sim.step(&halfcar_core::Input::rear_torque(run::REAR_TORQUE))
            .unwrap();
    }
    assert_eq!(f.truth, sim.outputs().values(sim.state()));
    let index = halfcar_core::Outputs::channel_index;
    assert_eq!(index("wheel_speed_R"), Some(run::WHEEL_SPEED_R));
    assert_eq!(index("pitch_rate"), Some(run::PITCH_RATE));
    let pitch_rate = run::PITCH_RATE;
    let noise = f.seen[pitch_rate] - f.truth[pitch_rate];
    assert!(noise != 0.0 && noise.abs() < 0.06, "noise {noise} rad/s");
    let wheel = run::WHEEL_SPEED_R;
    assert_eq!(f.seen[wheel], f.truth[wheel], "the dropout ended at 0.8 s");
    assert_eq!(f.active, 0b10, "only the noise is active at 1 s");
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn faulted_outputs_on_both_machines_equal_the_host_bit_for_bit() {
    assert_faulted_bit_identical(Cpu::CortexM7);
    assert_faulted_bit_identical(Cpu::CortexM4);
}

#[test]
fn host_run_is_a_real_standing_start() {
    // Guard against comparing two runs that did nothing: after 3 s at
    // 300 N·m the car moves forward at several m/s and its wheels turn.
    let (state, _) = host();
    let speed = state.qd[halfcar_core::coords::X_F];
    assert!(speed > 5.0 && speed < 40.0, "speed after 3 s: {speed} m/s");
    assert!(state.q[halfcar_core::coords::X_F] > 5.0);
    assert!(
        state.qd[halfcar_core::coords::THETA_WR] < 0.0,
        "rear wheel turns forward"
    );
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn cortex_m7_hardware_f64_equals_host_bit_for_bit() {
    assert_bit_identical(Cpu::CortexM7);
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn cortex_m4_software_f64_equals_host_bit_for_bit() {
    assert_bit_identical(Cpu::CortexM4);
}

/// `.text` + `.rodata` (what goes to flash besides the vector table) from
/// the ELF section headers.
fn flash_sections(elf: &PathBuf) -> (u64, u64) {
    use object::{Object, ObjectSection};
    let data = std::fs::read(elf).expect("read firmware ELF");
    let file = object::File::parse(&*data).expect("parse firmware ELF");
    let size = |name: &str| file.section_by_name(name).map(|s| s.size()).unwrap_or(0);
    (size(".text"), size(".rodata"))
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn firmware_fits_64_kib_flash_and_16_kib_stack() {
    for cpu in [Cpu::CortexM4, Cpu::CortexM7] {
        let report = firmware(cpu);
        let (text, rodata) = flash_sections(&report.elf);
        let stack_run = report.number("stack_run");
        let stack_eq = report.number("stack_equilibrium");
        println!(
            "{}: .text {text} B, .rodata {rodata} B, peak stack: run (model + RK4) {stack_run} B, equilibrium {stack_eq} B",
            cpu.name()
        );
        // A painted stack that was never touched would read 0: the run
        // must have used some, and the measurement must see it.
        assert!(
            stack_run > 1024,
            "{}: implausible stack measurement {stack_run}",
            cpu.name()
        );
        assert!(
            text + rodata < 64 * 1024,
            "{}: flash {} B over 64 KiB",
            cpu.name(),
            text + rodata
        );
        assert!(
            stack_run < 16 * 1024,
            "{}: run stack {stack_run} B over 16 KiB",
            cpu.name()
        );
    }
}

/// Instructions per SysTick tick under `-icount shift=0`: 1 ns per
/// instruction, SysTick clocked by the mps2 boards' 25 MHz SYSCLK.
const INSTRUCTIONS_PER_TICK: u64 = 40;

/// Instructions per RK4 step of the standing start on `cpu` (QEMU's count).
fn instructions_per_step(report: &Report) -> u64 {
    report.number("systick_run") * INSTRUCTIONS_PER_TICK / u64::from(run::STEPS)
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn instructions_per_rk4_step_are_counted_on_both_machines() {
    for cpu in [Cpu::CortexM4, Cpu::CortexM7] {
        let report = firmware(cpu);
        let per_step = instructions_per_step(report);
        println!(
            "{} ({}): {per_step} instructions per RK4 step (QEMU -icount, {} steps)",
            cpu.name(),
            cpu.machine(),
            run::STEPS
        );
        // A model evaluation is hundreds of flops: thousands of instructions
        // with an FPU, ten times more in software; a count outside that
        // means the clock did not run or did not stop.
        assert!(
            (2_000..2_000_000).contains(&per_step),
            "{}: implausible {per_step} instructions per step",
            cpu.name()
        );
    }
}

/// The documented instructions per RK4 step on `cpu`: the first number of
/// its row in docs/embedded.md's instruction table, and the README's
/// `N instructions (M4F), M (M7)`.
fn documented_instructions(cpu: Cpu) -> [(&'static str, u64); 2] {
    let number = |cell: &str| -> u64 {
        let digits: String = cell.chars().filter(char::is_ascii_digit).collect();
        digits.parse().expect("an instruction count")
    };
    let row = table_row(
        "docs/embedded.md",
        &format!("{}, `{}`", row_name(cpu), cpu.machine()),
    );
    let in_docs = number(row.split('|').nth(2).expect("a count column"));
    let row = table_row("README.md", "RK4 step on the firmware");
    let tag = match cpu {
        Cpu::CortexM4 => "(M4F)",
        Cpu::CortexM7 => "(M7)",
    };
    let cell = row.split('|').nth(2).expect("a value column");
    let part = cell
        .split(',')
        .find(|p| p.contains(tag))
        .unwrap_or_else(|| panic!("README.md: no {tag} count in `{cell}`"));
    let in_readme = number(part.split('(').next().unwrap_or(part));
    [("docs/embedded.md", in_docs), ("README.md", in_readme)]
}

/// The table row in `file` whose first cell starts with `first_cell`.
fn table_row(file: &str, first_cell: &str) -> String {
    let text = std::fs::read_to_string(root().join(file)).expect("read the documentation");
    text.lines()
        .find(|l| {
            l.trim_start_matches('|')
                .trim_start()
                .starts_with(first_cell)
        })
        .unwrap_or_else(|| panic!("{file}: no table row starting with `{first_cell}`"))
        .to_string()
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn documented_instruction_counts_match_the_measurement() {
    for cpu in [Cpu::CortexM4, Cpu::CortexM7] {
        let measured = instructions_per_step(firmware(cpu));
        for (file, documented) in documented_instructions(cpu) {
            let what = ["instructions per RK4 step"];
            assert_within_2_percent(file, cpu, &what, &[documented], &[measured], "");
        }
    }
}

/// The byte counts (`12 888 B`) of the table row in `file` whose first cell
/// starts with `row`.
fn documented_bytes(file: &str, row: &str) -> Vec<u64> {
    table_row(file, row)
        .split('|')
        .filter_map(|cell| cell.trim().strip_suffix(" B"))
        .map(|n| n.replace([' ', ','], "").parse().expect("byte count"))
        .collect()
}

/// What the test measured for `cpu`: `.text`, `.rodata`, stack of the
/// equilibrium and of the run [B].
fn measured_bytes(cpu: Cpu) -> [u64; 4] {
    let report = firmware(cpu);
    let (text, rodata) = flash_sections(&report.elf);
    [
        text,
        rodata,
        report.number("stack_equilibrium"),
        report.number("stack_run"),
    ]
}

fn row_name(cpu: Cpu) -> &'static str {
    match cpu {
        Cpu::CortexM4 => "Cortex-M4F",
        Cpu::CortexM7 => "Cortex-M7",
    }
}

/// Each `documented` figure within 2% of `measured`, `unit` after it.
fn assert_within_2_percent(
    file: &str,
    cpu: Cpu,
    what: &[&str],
    documented: &[u64],
    measured: &[u64],
    unit: &str,
) {
    assert_eq!(
        documented.len(),
        measured.len(),
        "{file}: columns of the {} row",
        row_name(cpu)
    );
    for ((name, d), m) in what.iter().zip(documented).zip(measured) {
        let drift = (*d as f64 - *m as f64).abs() / *m as f64;
        assert!(
            drift <= 0.02,
            "{file}, {} {name}: documented {d}{unit}, measured {m}{unit} ({:.1}% off): update it",
            row_name(cpu),
            drift * 100.0
        );
    }
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn embedded_doc_flash_and_stack_table_matches_the_measurement() {
    for cpu in [Cpu::CortexM4, Cpu::CortexM7] {
        let m = measured_bytes(cpu);
        let doc = documented_bytes("docs/embedded.md", row_name(cpu));
        let what = [".text", ".rodata", "stack (equilibrium)", "stack (run)"];
        assert_within_2_percent("docs/embedded.md", cpu, &what, &doc, &m, " B");
    }
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn readme_flash_and_stack_table_matches_the_measurement() {
    for cpu in [Cpu::CortexM4, Cpu::CortexM7] {
        let m = measured_bytes(cpu);
        let doc = documented_bytes("README.md", row_name(cpu));
        let what = [".text", ".rodata", "stack (run)"];
        assert_within_2_percent("README.md", cpu, &what, &doc, &[m[0], m[1], m[3]], " B");
    }
}

#[test]
#[cfg_attr(
    not(has_qemu),
    ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target: bash .ci/setup.d/30-embedded.sh"
)]
fn core_with_defmt_builds_for_the_target() {
    let out = run_with_timeout(
        cargo(&root())
            .args([
                "build",
                "--release",
                "-p",
                "halfcar-core",
                "--features",
                "defmt",
            ])
            .args(["--target", TARGET])
            .env(
                "CARGO_TARGET_DIR",
                root().join("firmware/target/core-defmt"),
            ),
        Duration::from_secs(900),
    );
    check(
        "halfcar-core --features defmt for thumbv7em-none-eabihf",
        &out,
    );
}
