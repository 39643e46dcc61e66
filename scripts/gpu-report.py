#!/usr/bin/env python3
"""scripts/gpu-report.py - the report of scripts/gpu-check.sh: reads its logs (env.log,
conformance.log, bench.log), its step table and the `rad bench` JSON of each size, and writes
gpu-check.json, gpu-check.md and bench.json into the output folder. Standard library only (the
GPU machine has no network to install anything)."""
import argparse
import glob
import json
import os
import re


def read(path):
    try:
        with open(path, errors="replace") as f:
            return f.read()
    except OSError:
        return ""


def steps_table(path):
    rows = []
    for line in read(path).splitlines():
        parts = line.split("\t")
        if len(parts) == 4:
            rows.append({"step": parts[0], "status": parts[1], "rc": int(parts[2]), "seconds": int(parts[3])})
    return rows


def machine(env_log):
    m = {}
    for line in env_log.splitlines():
        k, sep, v = line.partition(": ")
        if sep and k in ("date", "uname", "cpu", "load", "memory", "cc", "git", "gpu", "backends built"):
            m[k.replace(" ", "_")] = v.strip()
    m["notes"] = [l[len("gpu-check: "):] for l in env_log.splitlines() if l.startswith("gpu-check: ")]
    return m


def conformance(conf_log):
    """Per run (=== NAME lines) and per backend: passed/failed/skipped counts, the device line,
    the start-up skip reason."""
    runs, cur = [], None
    for line in conf_log.splitlines():
        m = re.match(r"^=== (conformance|gl frame) \[([^\]]*)\](.*)$", line)
        if m:
            kind, what, rest = m.groups()
            head = re.match(r"^: (ok|failed|timeout) \(rc (-?\d+), (\d+) s\)", rest)
            if head:
                if cur:
                    cur["status"], cur["rc"], cur["seconds"] = head.group(1), int(head.group(2)), int(head.group(3))
                continue
            if rest.startswith(": not run"):
                runs.append({"run": "%s [%s]" % (kind, what), "status": "not-run", "reason": rest[len(": not run, "):],
                             "backends": {}})
                cur = None
                continue
            cur = {"run": "%s [%s]" % (kind, what), "status": "running", "backends": {},
                   "env": {"RAD_GL_CONTEXT": what.split()[1]} if what.startswith("gl ") else {}}
            runs.append(cur)
            continue
        if cur is None:
            continue
        m = re.match(r"^(PASS|FAIL|SKIP) (?:conformance (\w+)|(gl) frame)\b:?\s*(.*)$", line)
        if m:
            res, b1, b2, text = m.groups()
            b = cur["backends"].setdefault(b1 or b2, {"passed": 0, "failed": 0, "skipped": 0, "failures": []})
            if res == "PASS":
                b["passed"] += 1
            elif res == "FAIL":
                b["failed"] += 1
                if len(b["failures"]) < 10:
                    b["failures"].append(text)
            else:
                b["skipped"] += 1
                if text.startswith("device starts:") or (b1 is None):
                    b["not_started"] = text.split(":", 1)[1].strip() if ":" in text else text
            continue
        m = re.match(r"^  (\w+) device: (.*) \(max tile \d+\)$", line)
        if m:
            cur["backends"].setdefault(m.group(1), {"passed": 0, "failed": 0, "skipped": 0, "failures": []})["device"] = m.group(2)
    for r in runs:
        if r["status"] == "running":
            r["status"] = "killed"
    return runs


def fmt_ms(row):
    if not row or row.get("status") != "ok" or row.get("ms") is None:
        return None
    return "%.3g (%.3g–%.3g)" % (row["ms"], row["ms_min"], row["ms_max"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--steps", required=True)
    ap.add_argument("--tmp", required=True)
    ap.add_argument("--sizes", required=True)
    ap.add_argument("--backends", default="")
    ap.add_argument("--quick", default="0")
    ap.add_argument("--budget", default="0")
    ap.add_argument("--skips", default="")
    a = ap.parse_args()

    env_log = read(os.path.join(a.out, "env.log"))
    steps = steps_table(a.steps)
    runs = conformance(read(os.path.join(a.out, "conformance.log")))
    sizes = [int(s) for s in a.sizes.split(",") if s]
    rows, size_status = [], []
    for n in sizes:
        st = next((s for s in steps if s["step"] == "bench n=%d" % n), None)
        path = os.path.join(a.tmp, "bench-%d.json" % n)
        got = []
        if os.path.exists(path):
            try:
                got = json.loads(read(path))
            except ValueError:
                got = []
        rows += got
        size_status.append({"n": n, "status": st["status"] if st else "not-run",
                            "seconds": st["seconds"] if st else 0, "rows": len(got)})
    with open(os.path.join(a.out, "bench.json"), "w") as f:
        json.dump(rows, f, indent=0)

    skips = dict(l.split("=", 1) for l in a.skips.splitlines() if "=" in l)
    # one verdict per backend (GL: per context path): failed > passed > not started
    verdict = {}
    for r in runs:
        for b, c in r["backends"].items():
            key = b + (" (%s)" % r["env"]["RAD_GL_CONTEXT"] if b == "gl" and r.get("env") else "")
            if "not selected" in c.get("not_started", ""):
                continue
            v = verdict.setdefault(key, {"passed": 0, "failed": 0, "skipped": 0, "device": None, "runs": []})
            if c.get("not_started") and not c["passed"] and not c["failed"]:
                v["not_started"] = c["not_started"]
            for k in ("passed", "failed", "skipped"):
                v[k] += c[k]
            v["device"] = v["device"] or c.get("device")
            if c["failures"]:
                v["failures"] = v.get("failures", []) + c["failures"]
            v["runs"].append(r["run"] + ": " + r["status"])
            if r["status"] in ("timeout", "killed"):
                v["timed_out"] = True
    for r in runs:  # runs the budget left out: their backends, unless another run covered them
        m = re.match(r"^(?:conformance|gl frame) \[(.*)\]$", r["run"])
        if r["status"] == "not-run" and m:
            names = m.group(1).split()
            keys = ["gl (%s)" % names[1]] if names[0] == "gl" and len(names) > 1 else names
            for key in keys:
                verdict.setdefault(key, {"passed": 0, "failed": 0, "skipped": 0, "device": None, "runs": [],
                                         "not_started": "not run (%s)" % r.get("reason", "")})
    for key, v in verdict.items():
        v["result"] = ("fail" if v["failed"] or v.get("timed_out") else
                       "pass" if v["passed"] and not v.get("not_started") else "not started")
    for b, why in skips.items():
        verdict[b] = {"result": "not built", "reason": why}

    report = {
        "schema": "rad-gpu-check/1",
        "quick": a.quick == "1",
        "budget_s": int(a.budget),
        "machine": machine(env_log),
        "backends_built": a.backends.split(),
        "steps": steps,
        "conformance": verdict,
        "conformance_runs": runs,
        "sizes": size_status,
        "rows": rows,
    }
    with open(os.path.join(a.out, "gpu-check.json"), "w") as f:
        json.dump(report, f, indent=1)

    m = report["machine"]
    md = []
    md.append("#### GPU check%s: %s" % (" (quick, local test)" if report["quick"] else "", m.get("date", "")))
    md.append("")
    builds = [s for s in steps if s["step"].startswith("build")]
    build = ("; ".join("%s %s (%d s)" % (s["step"], s["status"], s["seconds"]) for s in builds) or "not run")
    md.append("Machine: %s; %s; load %s; GPU: %s. Backends built: %s (%s). `scripts/gpu-check.sh`%s, git %s." % (
        m.get("cpu", "?"), m.get("memory", "?"), m.get("load", "?").split(" (")[0], m.get("gpu", "?"), " ".join(report["backends_built"]) or "none",
        build, " --quick" if report["quick"] else "", m.get("git", "?")))
    md.append("")
    md.append("| backend | device (driver) | conformance |")
    md.append("|---|---|---|")
    for key in sorted(verdict):
        v = verdict[key]
        if v["result"] == "not built":
            md.append("| %s | — | not built: %s |" % (key, v["reason"]))
        elif v["result"] == "not started" and v.get("not_started", "").startswith("not run"):
            md.append("| %s | — | %s |" % (key, v["not_started"]))
        elif v["result"] == "not started":
            md.append("| %s | — | driver did not start: %s |" % (key, v.get("not_started", "?")))
        else:
            md.append("| %s | %s | %s: %d passed, %d failed, %d skipped%s |" % (
                key, v.get("device") or "?", v["result"].upper(), v["passed"], v["failed"], v["skipped"],
                " (timed out)" if v.get("timed_out") else ""))
    md.append("")
    md.append("Synthetic S (`rad bench --synthetic N`), median ms of one relight (min–max), "
              "naive = k = 8 bounces on float F; BC1 = the default setting:")
    md.append("")
    md.append("| n | backend | device | naive k=8 | float S | BC1 | BC1 vs float S | BC1 vs naive |")
    md.append("|---|---|---|---|---|---|---|---|")
    skipped = []
    by = {}
    for r in rows:
        if r.get("variant") not in ("naive", "float", "bc1"):
            continue
        if r.get("variant") == "bc1" and r.get("setting") not in ("default", "", None):
            continue
        by.setdefault((r["n"], r["backend"]), {})[r["variant"]] = r
        if r.get("status") != "ok":
            skipped.append("n = %s %s %s: %s" % (r["n"], r["backend"], r["variant"], r.get("reason") or r.get("status")))
    order = {b: i for i, b in enumerate(["cpu", "gl", "vk", "cl"])}
    for (n, b) in sorted(by, key=lambda k: (k[0], order.get(k[1], 9), k[1])):
        v = by[(n, b)]
        dev = next((x.get("device") for x in v.values() if x.get("device")), "")
        cells = [fmt_ms(v.get(k)) or "skipped" for k in ("naive", "float", "bc1")]
        def ratio(k):
            if fmt_ms(v.get(k)) and fmt_ms(v.get("bc1")) and v["bc1"]["ms"] > 0:
                return "%.1f×" % (v[k]["ms"] / v["bc1"]["ms"])
            return "—"
        md.append("| %d | %s | %s | %s | %s | %s | %s | %s |" % (n, b, dev, cells[0], cells[1], cells[2],
                                                                ratio("float"), ratio("naive")))
    for s in size_status:
        if s["status"] != "ok":
            md.append("| %d | — | — | %s | | | | |" % (s["n"], {"timeout": "timed out", "no-time": "not run: budget spent",
                                                            "failed": "bench failed (bench.log)"}.get(s["status"], s["status"])))
    if skipped:
        md.append("")
        md.append("Skipped rows: " + "; ".join(skipped[:20]) + ("; …" if len(skipped) > 20 else "") + ".")
    total = next((s["seconds"] for s in steps if s["step"] == "total"), 0)
    md.append("")
    md.append("Wall clock: %d s of the %s s budget." % (total, a.budget))
    with open(os.path.join(a.out, "gpu-check.md"), "w") as f:
        f.write("\n".join(md) + "\n")


if __name__ == "__main__":
    main()
