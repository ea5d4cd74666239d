"""Identity check for refactors: every table and the model file, before against after.

    .venv/bin/python benchmarks/identity.py snapshot OUT.json [--preset demo|paper] [--data DIR]
    .venv/bin/python benchmarks/identity.py compare BEFORE.json AFTER.json

``snapshot`` generates the preset's virtual participants (seed 1) into DIR when DIR has no
manifest, runs ``hamp run`` into a fresh temporary database, and records for every table its
row count and the SHA-256 of its rows in a canonical order (all columns, sorted, floats as
their exact repr; wall times and code hashes of ``stage_runs`` left out), and the model
file's ``content_sha256`` (the hash of everything except ``created``). ``compare`` prints
each table that differs and exits 1 if any does.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import duckdb

HAMP = [sys.executable, "-m", "pipeline"]
#: bookkeeping columns that differ from run to run (wall times) or with the code (stage hashes)
VOLATILE = {"stage_runs": {"duration_s", "finished_at", "input_hash"}}


def table_digests(db: Path) -> dict[str, dict[str, object]]:
    """Row count and SHA-256 of the canonically ordered rows of every table in ``db``."""
    con = duckdb.connect(str(db), read_only=True)
    try:
        names = [r[0] for r in con.execute(
            "SELECT table_name FROM information_schema.tables WHERE table_schema = 'main' "
            "ORDER BY table_name").fetchall()]
        out: dict[str, dict[str, object]] = {}
        for name in names:
            cols = [r[0] for r in con.execute(
                "SELECT column_name FROM information_schema.columns WHERE table_name = ? "
                "ORDER BY ordinal_position", [name]).fetchall()
                if r[0] not in VOLATILE.get(name, set())]
            order = ", ".join(f'"{c}"' for c in cols)
            digest = hashlib.sha256()
            cur = con.execute(f'SELECT {order} FROM "{name}" ORDER BY {order}')
            n = 0
            while rows := cur.fetchmany(50_000):
                for row in rows:
                    digest.update(repr(row).encode())
                n += len(rows)
            out[name] = {"rows": n, "columns": cols, "sha256": digest.hexdigest()}
        return out
    finally:
        con.close()


def snapshot(out: Path, preset: str, data: Path | None) -> None:
    """Run the pipeline on ``preset`` and write the digests to ``out``."""
    with tempfile.TemporaryDirectory() as tmp:
        raw = data or Path(tmp) / "raw"
        if not (raw / "manifest.csv").exists():
            subprocess.run([*HAMP, "synth", "--out", str(raw), "--preset", preset, "--seed",
                            "1", "--no-progress"], check=True, stdout=subprocess.DEVNULL)
        db, model = Path(tmp) / "hamp.duckdb", Path(tmp) / "model.json"
        subprocess.run([*HAMP, "run", "--raw", str(raw), "--db", str(db), "--model",
                        str(model), "--no-progress"], check=True, stdout=subprocess.DEVNULL)
        body = json.loads(model.read_text(encoding="utf-8"))
        result = {"preset": preset, "tables": table_digests(db),
                  "model_content_sha256": body["content_sha256"]}
    out.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{out}: {len(result['tables'])} tables, model {result['model_content_sha256'][:12]}")


def compare(before: Path, after: Path) -> int:
    """Print the differences between two snapshots; 0 when identical."""
    a = json.loads(before.read_text(encoding="utf-8"))
    b = json.loads(after.read_text(encoding="utf-8"))
    bad = 0
    for name in sorted(set(a["tables"]) | set(b["tables"])):
        ta, tb = a["tables"].get(name), b["tables"].get(name)
        if ta != tb:
            bad += 1
            if ta is None or tb is None:
                print(f"{name}: only in {'after' if ta is None else 'before'}")
            else:
                print(f"{name}: rows {ta['rows']} → {tb['rows']}"
                      + ("" if ta["columns"] == tb["columns"] else ", columns differ")
                      + ("" if ta["sha256"] == tb["sha256"] else ", contents differ"))
    same_model = a["model_content_sha256"] == b["model_content_sha256"]
    print(f"{len(a['tables'])} tables, {bad} differ; model "
          + ("identical (apart from created)" if same_model else "DIFFERS"))
    return 0 if bad == 0 and same_model else 1


def main() -> int:
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("snapshot")
    p.add_argument("out", type=Path)
    p.add_argument("--preset", choices=("demo", "paper"), default="demo")
    p.add_argument("--data", type=Path, default=None)
    p = sub.add_parser("compare")
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    args = parser.parse_args()
    if args.command == "snapshot":
        snapshot(args.out, args.preset, args.data)
        return 0
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
