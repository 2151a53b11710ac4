#!/usr/bin/env python3
"""Whether two finished jobs of a phri server trained the same numbers, from its routes only.

Compares the checkpoints' tensors (the bytes after the safetensors header, and the tensor
table), the per-epoch validation metrics without their wall times, and the test metrics; the
checkpoints' metadata is shown where it differs (a later binary may record more config keys).
Prints one JSON object and exits 0 when all three are identical, 1 when not, 2 on bad input.

  python3 scripts/report/same-training.py --url http://127.0.0.1:8090 JOB_ID JOB_ID

With $PHRI_TOKEN set, every request carries it (a server with --token wants it on reads).
"""
import argparse
import hashlib
import json
import os
import struct
import sys
import urllib.error
import urllib.request


def fetch(url):
    token = os.environ.get("PHRI_TOKEN", "")
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    request = urllib.request.Request(url, headers=headers)
    try:
        with urllib.request.urlopen(request, timeout=60) as answer:
            return answer.read()
    except urllib.error.HTTPError as e:
        raise ValueError(f"GET {url}: HTTP {e.code}") from e


def tensors(blob):
    """The safetensors header (tensor table, metadata) and the tensor bytes of a checkpoint."""
    if len(blob) < 8:
        raise ValueError("checkpoint shorter than its header length")
    n = struct.unpack("<Q", blob[:8])[0]
    header = json.loads(blob[8 : 8 + n])
    metadata = header.pop("__metadata__", {})
    return header, metadata, blob[8 + n :]


def job_record(base, job_id):
    job = json.loads(fetch(f"{base}/api/v1/jobs/{job_id}"))
    if job.get("state") != "succeeded":
        raise ValueError(f"job {job_id} is {job.get('state')}, not succeeded")
    metrics = json.loads(fetch(f"{base}/api/v1/jobs/{job_id}/metrics"))
    epochs = [{k: v for k, v in e.items() if k != "seconds"} for e in metrics["epochs"]]
    table, metadata, data = tensors(fetch(f"{base}/api/v1/jobs/{job_id}/checkpoint"))
    return {"job": job, "epochs": epochs, "table": table, "metadata": metadata, "data": data}


def metadata_differences(a, b):
    out = {}
    for key in sorted(set(a) | set(b)):
        if key == "config":
            ca, cb = json.loads(a.get(key, "{}")), json.loads(b.get(key, "{}"))
            for k in sorted(set(ca) | set(cb)):
                if ca.get(k) != cb.get(k):
                    out[f"config.{k}"] = [ca.get(k), cb.get(k)]
        elif a.get(key) != b.get(key):
            out[key] = [a.get(key), b.get(key)]
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", required=True)
    parser.add_argument("jobs", nargs=2, type=int)
    o = parser.parse_args()
    base = o.url.rstrip("/")
    try:
        a, b = (job_record(base, j) for j in o.jobs)
    except (urllib.error.URLError, ValueError, KeyError) as e:
        print(f"same-training: {e}", file=sys.stderr)
        return 2
    result = {
        "jobs": o.jobs,
        "condition": [a["job"]["condition"], b["job"]["condition"]],
        "seed": [a["job"]["seed"], b["job"]["seed"]],
        "epochs": [len(a["epochs"]), len(b["epochs"])],
        "tensor_bytes_sha256": [hashlib.sha256(r["data"]).hexdigest() for r in (a, b)],
        "same_tensors": a["data"] == b["data"] and a["table"] == b["table"],
        "same_epoch_metrics": a["epochs"] == b["epochs"],
        "same_test_metrics": a["job"]["test"] == b["job"]["test"],
        "metadata_differences": metadata_differences(a["metadata"], b["metadata"]),
    }
    print(json.dumps(result, indent=1))
    same = result["same_tensors"] and result["same_epoch_metrics"] and result["same_test_metrics"]
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
