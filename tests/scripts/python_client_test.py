#!/usr/bin/env python3
"""The Python client (clients/python) against a real phri server: the session of
docs/python.md as written, then every call of the client with its answers checked, and a
refusal naming its field.

Usage: python_client_test.py PHRI_BINARY   (starts `phri serve` on a free loopback port with a
data folder of its own, removed at the end; exits non-zero on the first failure)
"""
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "clients", "python"))

from phri_client import Client, PhriError  # noqa: E402


def start_server(binary, data):
    log = open(os.path.join(data, "log"), "w+")
    proc = subprocess.Popen([binary, "serve", "--data", os.path.join(data, "server"), "--port", "0",
                             "--jobs", "2"], stdout=log, stderr=subprocess.STDOUT)
    for _ in range(300):
        log.seek(0)
        m = re.search(r"http://127\.0\.0\.1:(\d+)", log.read())
        if m:
            return proc, f"http://127.0.0.1:{m.group(1)}"
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    log.seek(0)
    raise RuntimeError("phri serve did not start:\n" + log.read())


def doc_session():
    """The python block of docs/python.md."""
    with open(os.path.join(ROOT, "docs", "python.md"), encoding="utf-8") as f:
        text = f.read()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1, "docs/python.md holds one python session"
    return blocks[0]


def check(condition, what):
    if not condition:
        raise AssertionError(what)
    print(f"ok: {what}")


def main():
    binary = sys.argv[1]
    data = tempfile.mkdtemp(prefix="phri-python-")
    proc = None
    cwd = os.getcwd()
    try:
        proc, url = start_server(binary, data)
        os.environ["PHRI_URL"] = url + "/api/v1"  # the client takes the API's URL too
        os.chdir(data)
        # 1. The documented session, as written.
        out = io.StringIO()
        namespace = {}
        stdout = sys.stdout
        sys.stdout = out
        try:
            exec(compile(doc_session(), "docs/python.md", "exec"), namespace)
        finally:
            sys.stdout = stdout
        printed = out.getvalue()
        check("400 config.lr_" in printed, "the session's refusal names config.lr_")
        check("Sequential" in printed, "the session loads the checkpoint as torch modules")

        # 2. Every call, its answers checked.
        phri = Client(url)
        sweep = namespace["sweep"]
        jobs = namespace["jobs"]
        check(len(jobs) == 4 and set(jobs["state"]) == {"succeeded"}, "four jobs succeeded")
        check(set(jobs["condition"]) == {"+D+A+C", "-D-A-C"}, "both conditions")
        for column in ("sweep_id", "sweep_name", "config.n_rc", "config.epochs", "test.obs_mse",
                       "best_test.action_mse", "best_epoch"):
            check(column in jobs.columns, f"jobs_frame has {column}")
        check(list(jobs["config.epochs"].unique()) == [2], "the config values per job")
        check(phri.job(int(jobs["job_id"].iloc[0]))["state"] == "succeeded", "job()")
        check(phri.sweep(sweep["id"])["tags"] == ["notebook"], "tag() set the sweep's tags")
        check(len(phri.datasets()) == 1 and len(phri.sweeps()) == 1, "datasets() and sweeps()")
        check(len(phri.jobs(sweep_id=sweep["id"], state="succeeded")) == 4, "jobs() with filters")
        check(len(phri.table(sweep["id"])["rows"]) == 2, "table()")
        check(len(phri.table(sweep["id"], checkpoint="best")["rows"]) == 2, "table() of best")
        curves = namespace["curves"]
        epochs = phri.epochs(int(jobs["job_id"].iloc[0]))
        check(sorted(epochs["epoch"].unique()) == [1, 2], "epochs() per epoch")
        check({"train", "val"} == set(epochs["split"]), "epochs() splits")
        check(len(curves[curves.metric == "obs_mse"]) == 2, "obs_mse once per epoch")
        latents = namespace["latents"]
        check({"trajectory", "split", "step", "s0", "s1", "s2"} <= set(latents.columns),
              "latents() columns")
        check(set(latents["split"]) == {"test"}, "latents() of the test split")
        last = phri.download_checkpoint(int(jobs["job_id"].iloc[0]), "last.safetensors")
        check(os.path.getsize(last) > 1000, "download_checkpoint() of the last epoch")
        # wait() with progress lines, and cancel().
        other = phri.submit(namespace["ds"]["id"], "to-cancel", preset="smoke",
                            conditions=["+D+A+C"], seeds=list(range(6)), config={"epochs": 50})
        cancelled = phri.cancel(other["id"])
        check(cancelled["cancelled_jobs"] >= 1, "cancel() stops the unfinished jobs")
        lines = io.StringIO()
        done = phri.wait(other["id"], timeout=60, poll=0.2, out=lines)
        check(done["state"] == "cancelled", "wait() returns the finished sweep")
        check("sweep" in lines.getvalue(), "wait() prints progress")
        # Refusals: a bad key names its field; an unknown job is 404; an unreachable server.
        try:
            phri.submit(namespace["ds"]["id"], "bad", config={"epochs": 0})
            check(False, "a bad config value is refused")
        except PhriError as e:
            check(e.status == 400 and e.field == "config.epochs", "a bad value names config.epochs")
        try:
            phri.job(999999)
            check(False, "an unknown job is refused")
        except PhriError as e:
            check(e.status == 404, "an unknown job is 404")
        try:
            Client("http://127.0.0.1:9", timeout=2).sweeps()
            check(False, "an unreachable server raises")
        except PhriError as e:
            check(e.status == 0 and "cannot reach" in e.message, "an unreachable server says so")
        print("python client: all checks passed")
        return 0
    finally:
        os.chdir(cwd)
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
        shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
