#!/usr/bin/python3
"""Ablation sweeps over hdpv_slam (the paper's Table I).

Runs hdpv_slam over a grid: densifier x theta (x loop closing) x sequences, as
independent processes (-j), resumable (a run whose metrics.json exists is
skipped; hdpv_slam writes its output folder atomically), and can print its job
list for a cluster scheduler (one shell command per line, e.g. for GNU parallel
or a Slurm job array running `--run-job INDEX`). Collects metrics.json files
into results.csv, table.md shaped like the paper's Table I, plot_<seq>.png
(ATE, RTE and RRE against theta for each densifier) and report.html (per
sequence the Table I grid, theta x densifier, linking each run's report, and
its plot).

Uses only the Python standard library, plus Debian's python3-matplotlib for
the plot.
"""
import argparse
import base64
import concurrent.futures
import csv
import html
import json
import os
import shlex
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", required=True, help="hdpv_slam config file")
    p.add_argument("--dataset", action="append", required=True, metavar="NAME=DIR",
                   help="a sequence to run on (repeatable)")
    p.add_argument("--out", required=True, help="sweep folder (runs/, results.csv, table.md, ...)")
    p.add_argument("--densifiers", default="interp,panodars", help="comma list (default: %(default)s)")
    p.add_argument("--thetas", default="off,1,2,3,4,5",
                   help="comma list of theta in metres, 'off' = no depth association (default: %(default)s)")
    p.add_argument("--loop-closing", default="default",
                   help="comma list of on/off/default (default: %(default)s = as in the config)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="extra hdpv_slam --set for every run (repeatable)")
    p.add_argument("-j", "--jobs", type=int, default=1, help="parallel runs (default: 1)")
    here = os.path.dirname(os.path.abspath(__file__))
    # Installed (P/bin/hdpv_ablation beside hdpv_slam) or in the source tree.
    default_bin = here if os.path.exists(os.path.join(here, "hdpv_slam")) else os.path.join(ROOT, "build", "bin")
    p.add_argument("--bin", default=default_bin, help="folder with hdpv_slam (default: %(default)s)")
    p.add_argument("--print-jobs", action="store_true", help="print one command per job and exit")
    p.add_argument("--run-job", type=int, metavar="INDEX", help="run only job INDEX (0-based) and exit")
    p.add_argument("--collect-only", action="store_true", help="only collect finished runs")
    a = p.parse_args(argv)
    a.datasets = []
    for d in a.dataset:
        if "=" not in d:
            p.error(f"--dataset {d}: expected NAME=DIR")
        name, path = d.split("=", 1)
        if not os.path.isdir(path):
            p.error(f"--dataset {d}: folder not found: {path}")
        a.datasets.append((name, os.path.abspath(path)))
    if not os.path.isfile(a.config):
        p.error(f"--config {a.config}: file not found")
    a.densifier_list = [x for x in a.densifiers.split(",") if x]
    for d in a.densifier_list:
        if d not in ("interp", "panodars"):
            p.error(f"--densifiers: unknown densifier '{d}' (valid: interp, panodars)")
    a.theta_list = []
    for t in a.thetas.split(","):
        if t == "off":
            a.theta_list.append(None)
        else:
            try:
                v = float(t)
            except ValueError:
                p.error(f"--thetas: '{t}' is not a number or 'off'")
            if v <= 0:
                p.error(f"--thetas: {t} must be > 0")
            a.theta_list.append(v)
    a.loop_list = [x for x in a.loop_closing.split(",") if x]
    for l in a.loop_list:
        if l not in ("on", "off", "default"):
            p.error(f"--loop-closing: '{l}' (valid: on, off, default)")
    if a.jobs < 1:
        p.error("-j must be >= 1")
    return a


def theta_label(t):
    return "off" if t is None else f"{t:g}"


def make_jobs(a):
    jobs = []
    for name, path in a.datasets:
        for dens in a.densifier_list:
            for theta in a.theta_list:
                for loop in a.loop_list:
                    jid = f"{name}__{dens}__theta-{theta_label(theta)}" + ("" if loop == "default" else f"__loop-{loop}")
                    out = os.path.join(os.path.abspath(a.out), "runs", jid)
                    cmd = [os.path.join(a.bin, "hdpv_slam"), "--config", os.path.abspath(a.config),
                           "--dataset", path, "--output", out, "--overwrite", "--quiet",
                           "--set", f"depth.densifier.method={dens}",
                           "--set", f"depth_association.enabled={'false' if theta is None else 'true'}"]
                    if theta is not None:
                        cmd += ["--set", f"depth_association.theta_m={theta:g}"]
                    if loop != "default":
                        cmd += ["--set", f"loop_closing.enabled={'true' if loop == 'on' else 'false'}"]
                    for s in a.set:
                        cmd += ["--set", s]
                    jobs.append(dict(id=jid, seq=name, densifier=dens, theta=theta, loop=loop, out=out, cmd=cmd))
    return jobs


def run_job(job):
    metrics = os.path.join(job["out"], "metrics.json")
    if os.path.isfile(metrics):
        return job["id"], "skipped (done)", 0.0
    t0 = time.time()
    os.makedirs(os.path.dirname(job["out"]), exist_ok=True)
    log = job["out"] + ".stderr.txt"
    with open(log, "w") as err:
        rc = subprocess.call(job["cmd"], stdout=subprocess.DEVNULL, stderr=err)
    dt = time.time() - t0
    if rc != 0:
        return job["id"], f"FAILED rc={rc} (see {log})", dt
    os.remove(log)
    return job["id"], "ok", dt


def collect(a, jobs):
    rows = []
    for j in jobs:
        m = os.path.join(j["out"], "metrics.json")
        if not os.path.isfile(m):
            continue
        with open(m) as f:
            met = json.load(f)
        rows.append(dict(sequence=j["seq"], densifier=j["densifier"], theta=theta_label(j["theta"]),
                         loop_closing=j["loop"], ate_m=met.get("ate_rmse_m"), rte_percent=met.get("rte_percent"),
                         rre_deg_per_m=met.get("rre_deg_per_m"), frames=met.get("frames"),
                         frames_lost=met.get("frames_lost"), loops_closed=met.get("loops_closed"),
                         fps=met.get("fps"), run=j["id"]))
    os.makedirs(a.out, exist_ok=True)
    fields = ["sequence", "densifier", "theta", "loop_closing", "ate_m", "rte_percent", "rre_deg_per_m",
              "frames", "frames_lost", "loops_closed", "fps", "run"]
    tmp = os.path.join(a.out, "results.csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, os.path.join(a.out, "results.csv"))

    def fmt(v, d):
        return "n/a" if v is None else f"{v:.{d}f}"

    names = {"interp": "bi-interpolation", "panodars": "depth estimation module (PanoDARS)"}
    md = ["| Sequence | Densification method | θ (m) | Loop closing | ATE (m) | RTE (%) | RRE (°/m) |",
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['sequence']} | {names[r['densifier']]} | {'N/A' if r['theta'] == 'off' else r['theta']} | "
                  f"{r['loop_closing']} | {fmt(r['ate_m'], 2)} | {fmt(r['rte_percent'], 2)} | {fmt(r['rre_deg_per_m'], 4)} |")
    tmp = os.path.join(a.out, "table.md.tmp")
    with open(tmp, "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(tmp, os.path.join(a.out, "table.md"))
    plots = plot(a, rows)
    write_html(a, md, plots, rows)
    return rows


def plot(a, rows):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("ablation: python3-matplotlib not installed, no plot written", file=sys.stderr)
        return {}
    out = {}
    panels = (("ate_m", "ATE (m)"), ("rte_percent", "RTE (%)"), ("rre_deg_per_m", "RRE (°/m)"))
    for seq in sorted({r["sequence"] for r in rows}):
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
        for dens in a.densifier_list:
            for loop in a.loop_list:
                sel = [r for r in rows if r["sequence"] == seq and r["densifier"] == dens and r["loop_closing"] == loop]
                rs = sorted((r for r in sel if r["theta"] != "off" and r["ate_m"] is not None),
                            key=lambda r: float(r["theta"]))
                off = [r for r in sel if r["theta"] == "off"]
                name = dens if len(a.loop_list) == 1 else f"{dens}, loop {loop}"
                for ax, (key, label) in zip(axes, panels):
                    line, = ax.plot([float(r["theta"]) for r in rs], [r[key] for r in rs], "o-", label=name)
                    if off and off[0][key] is not None:
                        ax.axhline(off[0][key], color=line.get_color(), ls="--", lw=1, label=f"{name}, no association")
                    ax.set_xlabel("θ (m)")
                    ax.set_ylabel(label)
                    ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8)
        fig.suptitle(f"Depth association threshold sweep — {seq}")
        fig.tight_layout()
        path = os.path.join(a.out, f"plot_{seq}.png")
        fig.savefig(path + ".tmp.png", dpi=100)
        os.replace(path + ".tmp.png", path)
        plt.close(fig)
        out[seq] = path
    return out


NAMES = {"interp": "bi-interpolation", "panodars": "depth estimation module (PanoDARS)"}
METRICS = (("ate_m", "ATE (m)", 2), ("rte_percent", "RTE (%)", 2), ("rre_deg_per_m", "RRE (°/m)", 4))


def grid_html(a, rows, seq, loop):
    """Table I for one sequence: a row per θ, ATE / RTE / RRE per densifier; the best of each metric in bold."""
    sel = [r for r in rows if r["sequence"] == seq and r["loop_closing"] == loop]
    if not sel:
        return ""
    thetas = [theta_label(t) for t in a.theta_list]
    best = {k: min((r[k] for r in sel if r[k] is not None), default=None) for k, _, _ in METRICS}
    h = "<table class='grid'><tr><th rowspan='2'>θ (m)</th>"
    h += "".join(f"<th colspan='3'>{html.escape(NAMES[d])}</th>" for d in a.densifier_list) + "</tr><tr>"
    h += "".join(f"<th>{html.escape(label)}</th>" for _ in a.densifier_list for _, label, _ in METRICS) + "</tr>"
    for t in thetas:
        h += f"<tr><th>{'N/A (off)' if t == 'off' else t}</th>"
        for d in a.densifier_list:
            r = next((x for x in sel if x["densifier"] == d and x["theta"] == t), None)
            for key, _, digits in METRICS:
                v = None if r is None else r[key]
                if v is None:
                    h += "<td class='na'>n/a</td>"
                    continue
                text = f"{v:.{digits}f}"
                link = os.path.relpath(os.path.join(a.out, "runs", r["run"], "report.html"), a.out)
                if os.path.isfile(os.path.join(a.out, link)):
                    text = f"<a href='{html.escape(link)}' title='{html.escape(r['run'])}'>{text}</a>"
                cls = " class='best'" if v == best[key] else ""
                h += f"<td{cls}>{text}</td>"
        h += "</tr>"
    return h + "</table>"


def write_html(a, md, plots, rows):
    head = [c.strip() for c in md[0].strip("|").split("|")]
    flat = "<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"
    for line in md[2:]:
        flat += "<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in line.strip("|").split("|")) + "</tr>"
    flat += "</table>"
    body = ""
    for seq in sorted({r["sequence"] for r in rows}):
        body += f"<h2>{html.escape(seq)}</h2>"
        for loop in a.loop_list:
            if len(a.loop_list) > 1:
                body += f"<h3>loop closing: {html.escape(loop)}</h3>"
            body += grid_html(a, rows, seq, loop)
        if seq in plots:
            with open(plots[seq], "rb") as f:
                b64 = base64.b64encode(f.read()).decode()
            body += (f"<figure><img alt='sweep plot {html.escape(seq)}' src='data:image/png;base64,{b64}'>"
                     "<figcaption>ATE, RTE and RRE against θ for each densifier; dashed: the same densifier "
                     "without depth association.</figcaption></figure>")
    doc = f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>hdpv ablation</title>
<style>body{{font:14px/1.45 system-ui,sans-serif;margin:0;color:#222}}main{{max-width:1340px;margin:0 auto;padding:8px 20px 40px}}
table{{border-collapse:collapse;margin:6px 0 12px}}td,th{{border:1px solid #d0d0d0;padding:4px 10px;text-align:right}}
th{{background:#f5f5f5;text-align:center}}td.best{{font-weight:700;background:#e6f4e6}}td.na{{color:#999}}
td a{{color:inherit;text-decoration:none;border-bottom:1px dotted #888}}img{{max-width:100%}}
figure{{margin:6px 0 18px}}figcaption{{font-size:12px;color:#555}}.cap{{color:#555;font-size:13px}}</style>
</head><body><main><h1>hdpv ablation sweep (Table I)</h1>
<p class='cap'>config: {html.escape(a.config)}; {len(rows)} runs. Each cell links to its run's report.html; the best
value of each metric on a sequence is in bold.</p>{body}<h2>All runs</h2>{flat}</main></body></html>"""
    path = os.path.join(a.out, "report.html")
    with open(path + ".tmp", "w") as f:
        f.write(doc)
    os.replace(path + ".tmp", path)


def main(argv):
    a = parse_args(argv)
    jobs = make_jobs(a)
    if a.print_jobs:
        for j in jobs:
            print(shlex.join(j["cmd"]))
        return 0
    if a.run_job is not None:
        if not 0 <= a.run_job < len(jobs):
            print(f"ablation: --run-job {a.run_job}: valid 0..{len(jobs) - 1}", file=sys.stderr)
            return 2
        jid, status, dt = run_job(jobs[a.run_job])
        print(f"{jid}: {status} {dt:.1f}s")
        return 0 if not status.startswith("FAILED") else 1
    failed = 0
    if not a.collect_only:
        with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as ex:
            for n, (jid, status, dt) in enumerate(ex.map(run_job, jobs), 1):
                print(f"[{n}/{len(jobs)}] {jid}: {status} {dt:.1f}s", file=sys.stderr)
                failed += status.startswith("FAILED")
    rows = collect(a, jobs)
    print(f"ablation: {len(rows)}/{len(jobs)} runs collected into {a.out}/results.csv, table.md, report.html")
    print(open(os.path.join(a.out, "table.md")).read())
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
