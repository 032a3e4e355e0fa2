"""bench/RESULTS.md from one bench run's figures (bench/out/bench.json)."""
from __future__ import annotations


def _m(v):
    return f"{v / 1e6:.2f} M" if isinstance(v, (int, float)) else "n/a"


def _all(vals):
    return ", ".join(f"{v / 1e6:.2f}" for v in vals)


def _all_x(vals):
    return ", ".join(f"{v:.2f}x" for v in vals)


def _target(ok):
    return "met" if ok else "**not met**"


def box_lines(o):
    """The thesis's box (bench.box) beside the periodic specimen at the same N, if it ran."""
    if "box_pps_1t_16k" not in o:
        return []
    b, ref = o, o["reference_path"]
    return [
        "## The thesis's box at its size (bench.box)", "",
        f"Campaign 1's law and dt (Eq. 3.23, N = 15: dt = {b['box_dt_s']:.4e} s), path {b['box_path']} at "
        f"{b['box_frequency_hz']:g} Hz from full amplitude, {b['box_steps']} timed steps, medians of {b['box_repeat']} alternating "
        f"runs. Box: {b['box_specimen']['source']} ({b['box_specimen']['n']} spheres in "
        f"{b['box_specimen']['edge_m'] * 1e3:g} mm, Z {b['box_specimen']['Z']:.2f}); periodic: "
        f"{b['periodic_specimen']['source']} ({b['periodic_specimen']['n']}, Z {b['periodic_specimen']['Z']:.2f}). "
        "Creation order, as the campaigns run; M particle-steps/s.", "",
        "| scene | 1 thread | 2 threads | 2 / 1 |", "|---|---|---|---|",
        f"| periodic, {b['periodic_specimen']['n']:,} | {_m(b['periodic_c1_pps_1t_16k'])} | {_m(b['periodic_c1_pps_2t_16k'])} | "
        f"{b['periodic_c1_pps_2t_16k'] / b['periodic_c1_pps_1t_16k']:.2f}x |",
        f"| box, {b['box_specimen']['n']:,} | {_m(b['box_pps_1t_16k'])} | {_m(b['box_pps_2t_16k'])} | {b['box_thread_speedup_16k']:.2f}x |",
        f"| box, {b['box_specimen']['n']:,}, energy bookkeeping on (as campaign 1 runs its box) | {_m(b['box_energy_pps_1t_16k'])} | "
        f"{_m(b['box_energy_pps_2t_16k'])} | {b['box_energy_pps_2t_16k'] / b['box_energy_pps_1t_16k']:.2f}x |", "",
        f"- The box / the periodic specimen: **{b['box_over_periodic_1t']:.2f}x** on 1 thread, "
        f"{b['box_over_periodic_2t']:.2f}x on 2 (target >= 0.9x: {_target(b['box_over_periodic_1t'] >= 0.9)}).",
        f"- Per force-carrying contact (the box carries {b['contacts_per_particle_box']:.2f} contacts per particle under "
        f"the path, the periodic specimen {b['contacts_per_particle_periodic']:.2f}): the box / the periodic "
        f"specimen {b['box_over_periodic_per_contact_1t']:.2f}x on 1 thread.",
        f"- The energy bookkeeping costs {b['box_energy_cost_1t']:.2f}x on 1 thread.",
        f"- **The reference path** (box, {ref['n']} spheres, {ref['frequency_hz']:g} Hz, {ref['cycles']} cycles = "
        f"{ref['steps'] / 1e6:.0f} M steps), as campaign 1 runs it: **{b['reference_path_wall_h_box_1t']:.1f} h** on "
        f"1 thread, **{b['reference_path_wall_h_box_2t']:.1f} h** on 2 (target <= 14 h on 2 cores: "
        f"{_target(b['reference_path_wall_h_box_2t'] <= 14)}); energy bookkeeping off: "
        f"{b['reference_path_wall_h_box_1t_energy_off']:.1f} h and {b['reference_path_wall_h_box_2t_energy_off']:.1f} h.",
        ""]


def write_results(o, a, path):
    cmd = "/usr/bin/python3 -m bench" + (" --quick" if a.quick else "") + (" --no-yade" if a.no_yade else "") + \
        (" --no-peers" if a.no_peers else "")
    lines = [
        "# Benchmark results", "",
        f"Command: `{cmd}` (from the repository root, after `bash scripts/setup.sh`). Every figure below "
        "comes from that one run; ratios are within the run. All figures: bench/out/bench.json.", "",
        f"Machine: {o['machine']['cpu']}, {o['machine']['cores']} cores; {o['machine']['platform']}; "
        f"engine_ext built by {o['machine'].get('compiler', 'unknown')}. "
        "A shared virtual machine: the same run can differ by 20 % from one minute to the next, so "
        "1- and 2-thread runs alternate and medians are reported.", "",
        f"Specimen: {o['n_particles']} equal spheres, d = 1.8 mm, E = 1e9 Pa, mu = 0.5, mu_r = 0.3, K0-consolidated "
        f"by engine_ext (e = {o['e']:.4f}). Load: constant-volume cyclic simple shear "
        f"gamma_xy = {o['gamma0']*100:.0f} % sin(2 pi {o['frequency_hz']:.0f} Hz t), dt = {o['dt_s']:.4e} s "
        f"(Eq. 3.23, N = 15) on every engine, {o['steps']} timed steps after 200 of warm-up.", "",
        "| engine | cores | particle-steps/s |", "|---|---|---|",
        f"| engine_ext (thesis law, rolling and twisting, reordered; pair loop {o['machine'].get('kernel_isa_auto', 'sse2')}) "
        f"| 1 thread | {_m(o['ext_pps_1t'])} "
        f"(median; all: {_all(o['ext_pps_1t_all'])}) |",
        f"| engine_ext | 2 threads, one process | {_m(o['ext_pps_2t'])} (median; all: {_all(o['ext_pps_2t_all'])}) |",
        f"| engine_ext | 1 process of 1 thread, pinned to one CPU | {_m(o['ext_jobs_pps_1'])} "
        f"(all, CPU {o.get('jobs_cpus', ['?', '?'])[0]} then {o.get('jobs_cpus', ['?', '?'])[1]}: {_all(o['ext_jobs_pps_1_all'])}) |",
        f"| engine_ext | 2 processes of 1 thread, one per CPU, side by side (sum) | {_m(o['ext_jobs_pps_2'])} "
        f"(all: {_all(o['ext_jobs_pps_2_all'])}) |",
        f"| engine_ext, rolling slot off | 1 thread | {_m(o['ext_pps_1t_rolling_off'])} (median) |",
        f"| engine_ext, creation order (no reordering) | 1 thread | {_m(o['ext_pps_1t_no_reorder'])} (median) |",
        f"| engine_ext, kernel_isa sse2 (one contact at a time: any x86-64) | 1 thread | {_m(o.get('ext_pps_1t_sse2'))} "
        f"(median; all: {_all(o.get('ext_pps_1t_sse2_all', []))}) |",
        f"| LAMMPS (Debian 20220106) pair_style granular | 1 MPI rank | {_m(o.get('lammps_pps_1t'))} |",
        f"| LAMMPS pair_style granular | 2 MPI ranks | {_m(o.get('lammps_pps_2t'))} |",
        f"| LIGGGHTS 3.8 pair_style gran | 1 MPI rank | {_m(o.get('liggghts_pps_1t'))} |",
        f"| YADE 2023.02a CohFrictMat | 1 thread | {_m(o.get('yade_pps_1t'))} |",
        f"| YADE 2023.02a CohFrictMat | 2 threads | {_m(o.get('yade_pps_2t'))} |", "",
        "## Against the targets", "",
    ]
    if "ratio_ext_over_lammps_1t" in o:
        r1 = o["ratio_ext_over_lammps_1t"]
        lines.append(f"- engine_ext / LAMMPS, one core: **{r1:.2f}x** (target >= 2x: {_target(r1 >= 2)}); "
                     f"two cores (engine_ext's faster design against 2 ranks): {o['ratio_ext_over_lammps_2t']:.2f}x.")
    if "liggghts_pps_1t" in o:
        lines.append(f"- engine_ext / LIGGGHTS, one core: {o['ext_pps_1t'] / o['liggghts_pps_1t']:.2f}x "
                     "(LIGGGHTS runs a lighter law: no twisting resistance, pure rather than simple shear; below).")
    if "ratio_ext_over_yade_1t" in o:
        r = o["ratio_ext_over_yade_1t"]
        lines.append(f"- engine_ext / YADE, one thread: **{r:.1f}x** (target >= 10x: {_target(r >= 10)}); "
                     f"two threads: {o['ratio_ext_over_yade_2t']:.1f}x.")
    ts, js = o["thread_speedup_ext"], o["jobs_speedup_ext"]
    lines += [
        f"- Two threads in one process / one thread (medians): **{ts:.2f}x** (target >= 1.7x: {_target(ts >= 1.7)}).",
        f"- Two threads / one at N = {o.get('threads_n', 16000)}, the thesis's size (medians of "
        f"{len(o.get('ext_pps_1t_16k_all', []))} runs each, alternating: 1 thread {_all(o.get('ext_pps_1t_16k_all', []))}, "
        f"2 threads {_all(o.get('ext_pps_2t_16k_all', []))} M): **{o.get('thread_speedup_16k', float('nan')):.2f}x** "
        f"(target >= 1.7x: {_target(o.get('thread_speedup_16k', 0) >= 1.7)}).",
        f"- Two 1-thread processes side by side / one alone (the process-per-job design of the campaign tables, "
        f"yade-batch `-j 2`; per repeat, the pair's sum over the mean of one job alone on each of the same two "
        f"CPUs, as the cores of a shared machine are not equally fast; median of "
        f"{_all_x(o.get('jobs_speedup_all', []))}): **{js:.2f}x** (target >= 1.9x: {_target(js >= 1.9)}).",
        f"- Memory: **{o['ext_bytes_per_particle']:.0f} bytes per particle** as the campaigns run (1 thread, "
        f"creation order: forces added in the pair loop; target <= 600: {_target(o['ext_bytes_per_particle'] <= 600)})"
        + (f"; {o['ext_bytes_per_particle_gather']:.0f} B with the gather (reordered or threads: per-pair torques "
           "and gather lists)" if "ext_bytes_per_particle_gather" in o else "") + ".",
        f"- Cost against N (1 thread, reordered, periodic replicas {o['scaling'][0]['n']} ... {o['largest_n']}, "
        f"fastest of {o.get('scaling_passes', 1)} passes per size): "
        f"exponent **{o['scaling_exponent']:.3f}** (target 1.00 +- 0.05: {_target(abs(o['scaling_exponent'] - 1) <= 0.05)}; "
        "why it grows: docs/performance_scaling.md, `/usr/bin/python3 -m bench.cold_cache`).",
        f"- Lane pair loop ({o['machine'].get('kernel_isa_auto', 'sse2')}) / one contact at a time (sse2), 1 thread "
        f"(medians): {o.get('lanes_gain', float('nan')):.2f}x; the motion is bitwise the same (bench.fingerprint).",
        f"- Reordering: {o['reorder_gain_2k']:.2f}x at {o['n_particles']} particles (medians), "
        f"{o['reorder_gain_largest']:.2f}x at {o['largest_n']} (single runs, 1 thread, against creation order).",
        f"- Time per force-carrying contact and step (1 thread): **{o['ext_ns_per_contact_step']:.0f} ns**.",
        f"- One reference campaign-1 path (16,672 particles, 5 Hz, 70 cycles = {o['reference_path_steps']/1e6:.0f} M "
        f"steps at {'campaign 1' if 'box_dt_s' in o else 'this bench'}'s dt), at the measured {o['reference_path_pps']/1e6:.2f} M particle-steps/s "
        f"(N = {o['reference_path_pps_at_n']}, 1 thread): **{o['reference_path_wall_h']:.0f} h** per path "
        "and core; with one path per core, two paths in that time"
        + (f"; one path on both cores (2 threads, N = {o.get('threads_n')}): "
           f"{o.get('reference_path_wall_h_2t_periodic', o.get('reference_path_wall_h_2t')):.0f} h"
           if "reference_path_wall_h_2t" in o else "")
        + (f"; as the campaigns run a path (1 thread, creation order, N = {o.get('threads_n')}: "
           f"{o['ext_pps_1t_16k_no_reorder']/1e6:.2f} M, median of {_all(o['ext_pps_1t_16k_no_reorder_all'])} M): "
           f"{o['reference_path_wall_h_campaign']:.0f} h." if "reference_path_wall_h_campaign" in o else "."), "",
        *box_lines(o),
        "## Cost against N", "",
        "| N | M particle-steps/s (fastest pass) | all passes | ns per contact-step | bytes/particle |",
        "|---|---|---|---|---|"]
    lines += [f"| {s['n']} | {s['pps']/1e6:.2f} | {', '.join(f'{v/1e6:.2f}' for v in s.get('pps_all', [s['pps']]))} "
              f"| {s['ns_per_contact_step']:.0f} | {s['bytes_per_particle']:.0f} |" for s in o["scaling"]]
    lines += ["", f"At N = {o['largest_n']} without reordering: {o['largest_pps_no_reorder']/1e6:.2f} M.", ""]
    for peer, key in (("LAMMPS", "lammps_run_1t"), ("LIGGGHTS", "liggghts_run_1t")):
        run = o.get(key)
        if not run:
            err = o.get(key.replace("run", "error"))
            if err:
                lines += [f"{peer}: not run ({err}).", ""]
            continue
        col = peer.lower()
        lines += [f"## {peer}'s law against the thesis's, term by term", "",
                  f"Deck: `{run['deck']}` (written by studies/interop/{col}.py). Stress after the run, kPa "
                  f"(compression-positive): sigma_xx {run['stress_kPa'][0][0]:.2f}, sigma_zz "
                  f"{run['stress_kPa'][2][2]:.2f}, sigma_xy {run['stress_kPa'][0][1]:.3f}; engine_ext: sigma_xx "
                  f"{o['ext_run_1t']['stress_kPa'][0][0]:.2f}, sigma_zz {o['ext_run_1t']['stress_kPa'][2][2]:.2f}, "
                  f"sigma_xy {o['ext_run_1t']['stress_kPa'][0][1]:.3f}.", "",
                  f"| term | thesis / engine_ext | {peer} |", "|---|---|---|"]
        lines += [f"| {d['term']} | {d['thesis']} | {d[col]} |" for d in run["law_differences"]]
        lines.append("")
    lines += ["Where the time goes, and why two threads in one process pay less than two processes: "
              "docs/performance.md.", ""]
    path.write_text("\n".join(lines))
