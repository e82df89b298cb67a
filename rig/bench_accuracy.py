"""`droplet-rig bench accuracy`: tilt error of our C filter beside x-io Fusion 1.3,
accelerometer-only tilt and the hobby Euler-angle complementary filter, on the same raw samples
of rig/data/accuracy.yaml; the firmware's own output on the emulated board; the filter's cost on
the ATmega328P (cycles counted in simavr). Writes the `accuracy` section of docs/benchmarks.md.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import re
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np

from rig import accuracy, benchdoc, filterlib, protocol, startup
from rig.accuracy import SEGMENTS, RawRun
from rig.script import TiltScript

ROOT = Path(__file__).resolve().parent.parent
CYCLES_SRC = ROOT / "firmware" / "filter_cycles"
CYCLES_BUILD = ROOT / "firmware" / "build" / "filter-cycles"
SHAKING = "shaking 1.5 g, 5-10 Hz"
CPU_HZ = 16_000_000


def _cell(stats: dict, name: str, seg: str) -> str:
    rms, mx = stats[name][seg]
    return f"{rms:.3f} / {mx:.2f}"


def _stats(result: accuracy.Result) -> dict:
    return {name: {seg: (r, m) for seg, r, m in result.segment_stats(name)} for name in result.errors_deg}


def table(result: accuracy.Result) -> str:
    """Markdown table: RMS / max tilt error (deg) per segment and filter."""
    stats = _stats(result)
    names = list(result.errors_deg)
    head = "| segment | " + " | ".join(accuracy.FILTER_TITLES[n] for n in names) + " |"
    lines = [head, "|---|" + "---:|" * len(names)]
    for seg in [s for s, _a, _b in SEGMENTS] + ["overall"]:
        label = f"**{seg}**" if seg == "overall" else seg
        lines.append(f"| {label} | " + " | ".join(_cell(stats, n, seg) for n in names) + " |")
    return "\n".join(lines)


def goals(cal: accuracy.Result, uncal: accuracy.Result) -> list[tuple[str, str, bool]]:
    """(goal, measured, reached) for issue 3 item 4."""
    ours, fusion = cal.overall_rms("ours"), cal.overall_rms("fusion")
    shake = cal.segment_max("ours", SHAKING)
    settle = cal.settle_time("ours", 1.0)
    u_ours, u_fusion = uncal.overall_rms("ours"), uncal.overall_rms("fusion")
    return [
        ("calibrated: overall RMS <= 0.2 deg", f"{ours:.3f} deg", ours <= 0.2),
        ("calibrated: overall RMS <= 1.3x Fusion's", f"{ours / fusion:.2f}x ({fusion:.3f} deg)", ours <= 1.3 * fusion),
        ("calibrated: max while shaken <= 1.5 deg", f"{shake:.2f} deg", shake <= 1.5),
        ("calibrated: under 1 deg within 0.5 s of the still start", f"{settle:.3f} s", settle <= 0.5),
        ("uncalibrated: RMS within 1.1x Fusion's", f"{u_ours / u_fusion:.2f}x ({u_ours:.2f} vs {u_fusion:.2f} deg)",
         u_ours <= 1.1 * u_fusion),
    ]


def variants() -> list[tuple[str, TiltScript]]:
    """The fixed trajectory with other sensors and rates, to show how the comparison holds up."""
    base = accuracy.load_default()
    out = []
    for label, sensor_kw, rate in (
        ("gyro scale error +1.5, -1, +2 %", {"gyro_scale_error": (0.015, -0.01, 0.02)}, None),
        ("noise doubled (6 mg, 0.1 deg/s)", {"accel_noise_g": 0.006, "gyro_noise_rad_s": math.radians(0.1)}, None),
        ("100 Hz", {}, 100),
        ("1000 Hz", {}, 1000),
    ):
        script = copy.copy(base)
        script.sensor = dataclasses.replace(base.sensor, **sensor_kw)
        if rate:
            script.rate_hz = rate
        out.append((label, script))
    return out


def variant_table() -> str:
    """Overall RMS and shaking max, ours against Fusion, calibrated, per variant."""
    lines = ["| variant (calibrated) | our C filter: RMS / max shaken | Fusion 1.3: RMS / max shaken |",
             "|---|---:|---:|"]
    for label, script in variants():
        r = accuracy.evaluate(script, "six", filters=("ours", "fusion"))
        lines.append(f"| {label} | {r.overall_rms('ours'):.3f} / {r.segment_max('ours', SHAKING):.2f} | "
                     f"{r.overall_rms('fusion'):.3f} / {r.segment_max('fusion', SHAKING):.2f} |")
    return "\n".join(lines)


def emulated_board_rows() -> list[str]:
    """The firmware's own SAMPLE gravity against the truth, LEVEL sent at start (emulated board)."""
    script = accuracy.load_default()
    run = accuracy.run_on_emulated_board(script, [protocol.Command(protocol.CommandId.LEVEL, 1, 0)])
    truth = script.trajectory.truth(run.t).gravity
    err = accuracy.tilt_error_deg(run.gravity_q14.astype(float) / 16384, truth)
    calibrated = (run.flags & protocol.SampleFlag.ACCEL_CALIBRATED) != 0
    t_cal = float(run.t[np.argmax(calibrated)])
    after = run.t >= t_cal + 0.5
    shaking = (run.t >= 31.0) & (run.t < 41.0)
    cal = filterlib.AccelCal()
    cal.level(run.accel[run.t < t_cal])
    fusion = accuracy.tilt_error_deg(
        accuracy.run_fusion(RawRun(run.t, truth, cal.apply(run.accel), run.gyro, script.rate_hz, "level")), truth)
    plain = accuracy.run_on_emulated_board(script)
    host_plain = filterlib.TiltFilter(script.rate_hz).run(plain.accel, plain.gyro)[1]
    identical = np.array_equal(host_plain, plain.gravity_q14)
    truth_gravity = script.trajectory.truth(plain.t).gravity
    return [
        f"- Emulated board (the firmware .elf in simavr, its virtual MPU-6050 applying the script's errors), "
        f"LEVEL sent at start, calibrated from t = {t_cal:.3f} s: {len(run.t)} samples; from 0.5 s after "
        f"the calibration: RMS {accuracy.rms(err[after]):.3f} deg, max {err[after].max():.2f} deg, max while "
        f"shaken {err[shaking].max():.2f} deg; Fusion on the same raw counts levelled the same way: "
        f"RMS {accuracy.rms(fusion[after]):.3f} deg.",
        f"- Without LEVEL (uncalibrated, 30 mg bias): RMS "
        f"{accuracy.rms(accuracy.tilt_error_deg(plain.gravity_q14.astype(float) / 16384, truth_gravity)):.2f} deg; "
        f"the host library fed the SAMPLEs' raw counts reproduces all {len(plain.t)} gravity outputs "
        f"{'bit for bit' if identical else 'NOT bit for bit'}.",
    ]


def startup_results(on_board: bool) -> list[startup.StartupResult]:
    """The start-up motions of rig/data/startup/: the firmware's SAMPLE gravity on the emulated
    board (on_board), else the host library on rig.imu_model counts; Fusion on the same counts."""
    return [startup.evaluate_board(s) if on_board else startup.evaluate_host(s) for s in startup.scripts()]


def startup_table(results: list[startup.StartupResult]) -> str:
    """Markdown: per start-up motion, time to 1 deg after the hand stops, RMS and max from 0.5 s
    after it, ours beside Fusion's."""
    lines = ["| start-up motion (held still from 3 s) | ours: time to 1 deg | ours: RMS / max after | "
             "Fusion: time to 1 deg | Fusion: RMS / max after | Fusion, bias known: time / RMS after |",
             "|---|---:|---:|---:|---:|---:|"]
    for r in results:
        end = r.t[-1] - r.t_still
        def when(x: startup.Settling) -> str:
            return f"{x.time_to_limit_s:.3f} s" if x.time_to_limit_s < end else f"not within {end:.0f} s"
        lines.append(f"| {r.name} | {when(r.ours)} | {r.ours.rms_after_deg:.2f} / {r.ours.max_after_deg:.2f} | "
                     f"{when(r.fusion)} | {r.fusion.rms_after_deg:.2f} / {r.fusion.max_after_deg:.2f} | "
                     f"{when(r.fusion_known_bias)} / {r.fusion_known_bias.rms_after_deg:.2f} |")
    return "\n".join(lines)


def startup_goals(results: list[startup.StartupResult]) -> list[tuple[str, str, bool]]:
    """(goal, measured, reached) of issue 17 item 1 over all start-up motions."""
    worst_t = max(r.ours.time_to_limit_s for r in results)
    worst_rms = max(r.ours.rms_after_deg for r in results)
    return [("start-up motions: within 1 deg <= 0.5 s after held still", f"worst {worst_t:.3f} s",
             worst_t <= startup.SETTLE_GOAL_S),
            ("start-up motions: RMS <= 1 deg from then on", f"worst {worst_rms:.2f} deg", worst_rms <= startup.RMS_GOAL_DEG)]


def avr_cycles() -> dict[str, tuple[float, int, int]] | None:
    """Cycles of tf_update on the ATmega328P (simavr), per path: name -> (mean, max, n); None if
    avr-gcc or libsimavr is missing."""
    if not shutil.which("avr-gcc") or not Path("/usr/include/simavr/sim_avr.h").exists():
        return None
    CYCLES_BUILD.mkdir(parents=True, exist_ok=True)
    elf, host = CYCLES_BUILD / "cycles.elf", CYCLES_BUILD / "filter-cycles"
    core = ROOT / "firmware" / "core"
    subprocess.run(["avr-gcc", "-std=gnu99", "-mmcu=atmega328p", "-DF_CPU=16000000UL", "-Os", "-Wall", "-Wextra",
                    "-Werror", f"-I{core}", str(CYCLES_SRC / "avr_main.c"), str(core / "tilt_filter.c"), "-o", str(elf)],
                   check=True, capture_output=True)
    subprocess.run(["gcc", "-std=gnu99", "-O2", "-Wall", "-Wextra", "-Werror", "-I/usr/include/simavr",
                    str(CYCLES_SRC / "host_main.c"), "-o", str(host), "-lsimavr", "-lutil", "-lm"],
                   check=True, capture_output=True)
    nm = subprocess.run(["avr-nm", str(elf)], check=True, capture_output=True, text=True).stdout
    addr = re.search(r"^([0-9a-f]+) \w tf_cycles$", nm, re.M).group(1)
    out = subprocess.run([str(host), str(elf), "0x" + addr, "32"], check=True, capture_output=True, text=True).stdout
    hex_line = next(line for line in out.splitlines() if re.fullmatch(r"[0-9a-f]{64}", line.strip()))
    raw = bytes.fromhex(hex_line.strip())
    rows = {}
    for k, name in enumerate(("start-up learning", "accelerometer used", "accelerometer rejected")):
        total, mx, n = struct.unpack_from("<IHH", raw, 8 * k)
        rows[name] = (total / max(n, 1), mx, n)
    return rows


def avr_flash_bytes() -> int | None:
    """Flash bytes of tilt_filter.c alone, avr-gcc -Os (text of the object)."""
    if not shutil.which("avr-gcc"):
        return None
    obj = CYCLES_BUILD / "tilt_filter.o"
    CYCLES_BUILD.mkdir(parents=True, exist_ok=True)
    subprocess.run(["avr-gcc", "-std=gnu99", "-mmcu=atmega328p", "-Os", "-c", str(ROOT / "firmware" / "core" / "tilt_filter.c"),
                    "-o", str(obj)], check=True, capture_output=True)
    out = subprocess.run(["avr-size", str(obj)], check=True, capture_output=True, text=True).stdout
    return int(out.splitlines()[1].split()[0])


def run(args) -> int:
    script = accuracy.load_default()
    cal = accuracy.evaluate(script, "six")
    level = accuracy.evaluate(script, "level")
    uncal = accuracy.evaluate(script, "none")
    s = script.sensor
    parts = [
        "## Tilt filter accuracy",
        "",
        f"Command: `droplet-rig bench accuracy`. Machine: {benchdoc.machine_line()} (shared with other "
        "jobs: the accuracy figures are deterministic, the emulated run only takes longer).",
        "",
        f"Trajectory `rig/data/accuracy.yaml` ({script.duration:.0f} s at {script.rate_hz} Hz, seed {script.seed}): "
        "holds, slow tilts to 35 deg, flicks peaking at 300 deg/s, shaking 1.5 g at 7, 10 and 5 Hz with "
        "the tilt steady, a full yaw turn at 30 deg pitch. Raw counts from `rig.imu_model`: accel noise "
        f"{s.accel_noise_g * 1e3:.0f} mg, gyro noise {math.degrees(s.gyro_noise_rad_s):.2f} deg/s RMS, gyro bias "
        f"{', '.join(f'{math.degrees(b):g}' for b in s.gyro_bias_rad_s)} deg/s, accel bias "
        f"{', '.join(f'{b * 1e3:g}' for b in s.accel_bias_g)} mg, accel scale error "
        f"{', '.join(f'{e * 100:+g}' for e in s.accel_scale_error)} %, 16-bit rounding. Every filter gets the "
        "same raw samples and the same 2 s start-up gyro average (Fusion then runs its `Bias`; gain 0.5, "
        "rejection 10 deg, timeout 5 s). Calibrated = the firmware's six-position solver "
        "(`tf_accel_cal_six`) on 1 s poses held 1.5 deg off true. Tilt error = angle between estimated "
        "and true gravity. Cells: RMS / max in degrees.",
        "",
        "### Calibrated (six positions)",
        "",
        table(cal),
        "",
        "### Uncalibrated (the 30 mg bias left in)",
        "",
        table(uncal),
        "",
        f"Level calibration only (flat on the desk, scale errors left): our filter "
        f"{level.overall_rms('ours'):.3f} deg RMS, Fusion {level.overall_rms('fusion'):.3f} deg.",
        "",
        "### Other sensors and rates (same trajectory and seed)",
        "",
        variant_table(),
        "",
        "### Goals (issue 3, item 4; issue 17, item 1)",
        "",
        "| goal | measured | reached |",
        "|---|---|---|",
    ]
    parts += [f"| {g} | {m} | {'yes' if ok else 'NO'} |" for g, m, ok in goals(cal, uncal)]
    on_board = not args.quick
    try:
        started = startup_results(on_board)
    except Exception as exc:  # the emulator is another part: report, fall back to the host library
        parts.append(f"| start-up motions | emulated board not run: {exc} | NO |")
        on_board, started = False, startup_results(False)
    start_goals = startup_goals(started)
    parts += [f"| {g} | {m}{'' if on_board else ' (host library)'} | {'yes' if ok else 'NO'} |"
              for g, m, ok in start_goals]
    parts += [
        "",
        "### Start-up: moved while booting, then held still (issue 17)",
        "",
        ("The firmware's own SAMPLE gravity on the emulated board" if on_board else
         "Our filter through the host library on `rig.imu_model` counts (--quick; the emulated board not run)")
        + ", for the start-up motions of `rig/data/startup/`: tilted around by hand (0.5, 1, 2 Hz, up to 30 deg, "
        "yaw up to 270 deg, 0.1-0.3 g of hand translation) during the first 3 s after reset, then held still "
        "at a tilt, put down flat, or held upside down; gyro bias 1.5-3 deg/s per axis, accelerometer offsets "
        "of 3-5 mg and 0.2-0.5 % scale errors, uncalibrated. Time to 1 deg: from the hand stopping until the "
        "tilt error stays under 1 deg to the end (5 s later); RMS / max from 0.5 s after the hand stops. "
        "Fusion (imufusion 1.3) on the same raw counts as shipped for a start: its start-up gain ramp, gain "
        "0.5, rejection 10 deg, timeout 5 s, its `Bias` from a zero offset (stationary below 3 deg/s for 3 s); "
        "a still start-up to average does not exist here; and, as its best case, Fusion given the true gyro bias "
        "(an oracle no board has). Goal: within 1 deg 0.5 s after held still, RMS <= 1 deg after.",
        "",
        startup_table(started),
    ]
    parts += ["", "### The firmware itself", ""]
    if not args.quick:
        try:
            parts += emulated_board_rows()
        except Exception as exc:  # the emulator is another part: report, keep the table
            parts.append(f"- Emulated board not run: {exc}")
    else:
        parts.append("- Emulated board skipped (--quick).")
    try:
        cycles, flash = avr_cycles(), avr_flash_bytes()
    except (subprocess.CalledProcessError, StopIteration, OSError) as exc:
        cycles, flash = None, None
        parts.append(f"- AVR cycle count failed: {exc}")
    if cycles:
        used = cycles["accelerometer used"]
        parts.append(
            "- Cost on the ATmega328P at 16 MHz (avr-gcc -Os, cycles counted by Timer1 in simavr over "
            "2400 updates; `firmware/filter_cycles/`): "
            + "; ".join(f"{k}: mean {m:,.0f}, max {x:,} cycles" for k, (m, x, _n) in cycles.items())
            + f". The common case ({used[0]:,.0f} cycles = {used[0] / CPU_HZ * 1e3:.2f} ms) takes "
            f"{used[0] * 200 / CPU_HZ * 100:.1f} % of the CPU at 200 Hz, {used[0] * 1000 / CPU_HZ * 100:.0f} % at 1000 Hz."
            + (f" tilt_filter.c is {flash:,} bytes of flash." if flash else ""))
    elif flash is None and cycles is None and not parts[-1].startswith("- AVR cycle count failed"):
        parts.append("- AVR cycle count skipped: avr-gcc or libsimavr missing.")
    md = "\n".join(parts)
    print(md)
    if not args.no_write:
        benchdoc.update_section("accuracy", md)
    return 0 if all(ok for _g, _m, ok in goals(cal, uncal) + start_goals) else 1
