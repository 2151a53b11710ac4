"""A client of a phri server for notebooks and scripts (docs/python.md).

Standard library only for HTTP; tables come back as pandas DataFrames when pandas is installed
and as lists of dicts otherwise. The server's URL and token come from the arguments or from
PHRI_URL and PHRI_TOKEN (as for the phri command).

    from phri_client import Client
    phri = Client()                       # PHRI_URL, default http://127.0.0.1:8080
    jobs = phri.jobs_frame()              # every job of every sweep, one row each
"""
import json
import os
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

__all__ = ["Client", "PhriError"]

try:  # optional: tables as DataFrames
    import pandas as _pandas
except ImportError:  # pragma: no cover - exercised where pandas is absent
    _pandas = None

_DONE = {"succeeded", "failed", "cancelled"}


class PhriError(Exception):
    """A refusal of the server (4xx/5xx) or a failure to reach it.

    status: the HTTP status (0 when the server was not reached); code, message and field: the
    server's error answer ({"error": {"code", "message", "field"}}), field naming the offending
    input (e.g. "config.lr")."""

    def __init__(self, status, code, message, field=None):
        super().__init__(f"{message} (field {field})" if field else message)
        self.status, self.code, self.message, self.field = status, code, message, field


def _table(rows):
    return _pandas.DataFrame(rows) if _pandas is not None else rows


def _flatten(prefix, value, out):
    """Nested dicts as dotted keys: {"test": {"obs_mse": 1}} → {"test.obs_mse": 1}."""
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    else:
        out[prefix] = value


class Client:
    """One phri server. Every method raises PhriError on a refusal."""

    def __init__(self, url=None, token=None, timeout=60):
        url = (url or os.environ.get("PHRI_URL") or "http://127.0.0.1:8080").rstrip("/")
        if url.endswith("/api/v1"):
            url = url[: -len("/api/v1")]
        self.url = url
        self.token = token if token is not None else os.environ.get("PHRI_TOKEN")
        self.timeout = timeout

    # --- HTTP -------------------------------------------------------------------------------
    def _request(self, method, path, body=None, query=None, raw=False):
        url = f"{self.url}/api/v1{path}"
        if query:
            url += "?" + urllib.parse.urlencode({k: v for k, v in query.items() if v is not None})
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(url, data=data, method=method)
        if data is not None:
            req.add_header("Content-Type", "application/json")
        if self.token:
            req.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as res:
                payload = res.read()
        except urllib.error.HTTPError as e:
            raise self._refusal(e.code, e.read()) from None
        except urllib.error.URLError as e:
            raise PhriError(0, "unreachable", f"cannot reach {self.url}: {e.reason}") from None
        if raw:
            return payload
        return json.loads(payload) if payload else None

    @staticmethod
    def _refusal(status, payload):
        try:
            err = json.loads(payload)["error"]
            return PhriError(status, err.get("code"), err.get("message"), err.get("field"))
        except (ValueError, KeyError, TypeError):
            return PhriError(status, "http_error", f"HTTP {status}: {payload[:200]!r}")

    def _all(self, path, query=None):
        """Every item of a paged list route."""
        items, offset = [], 0
        while True:
            page = self._request("GET", path, query={**(query or {}), "limit": 500, "offset": offset})
            items += page["items"]
            offset += len(page["items"])
            if not page["items"] or offset >= page["total"]:
                return items

    # --- reading ----------------------------------------------------------------------------
    def datasets(self):
        return self._all("/datasets")

    def sweeps(self, tag=None, state=None):
        return self._all("/sweeps", {"tag": tag, "state": state})

    def sweep(self, sweep_id):
        return self._request("GET", f"/sweeps/{int(sweep_id)}")

    def jobs(self, sweep_id=None, state=None, tag=None):
        return self._all("/jobs", {"sweep_id": sweep_id, "state": state, "tag": tag})

    def job(self, job_id):
        return self._request("GET", f"/jobs/{int(job_id)}")

    def table(self, sweep_id, checkpoint="last"):
        """The sweep's results table (GET /sweeps/{id}/table) as returned."""
        return self._request("GET", f"/sweeps/{int(sweep_id)}/table", query={"checkpoint": checkpoint})

    def jobs_frame(self, sweep_ids=None):
        """One row per job across sweeps (all, or those given): sweep_id, sweep_name, job_id,
        condition, seed, state, epoch, best_epoch, every config value (config.<key>), the last
        epoch's test metrics (test.<metric>) and the best epoch's (best_test.<metric>); open-loop
        curves are left out (see epochs())."""
        sweeps = self.sweeps() if sweep_ids is None else [self.sweep(s) for s in sweep_ids]
        rows = []
        for s in sweeps:
            for j in self.jobs(sweep_id=s["id"]):
                row = {"sweep_id": s["id"], "sweep_name": s.get("name"), "job_id": j["id"],
                       "condition": j["condition"], "seed": j["seed"], "state": j["state"],
                       "epoch": j.get("epoch"), "best_epoch": j.get("best_epoch")}
                _flatten("config", j.get("config") or {}, row)
                for part in ("test", "best_test"):
                    for k, v in (j.get(part) or {}).items():
                        if not isinstance(v, list):
                            row[f"{part}.{k}"] = v
                rows.append(row)
        return _table(rows)

    def epochs(self, job_id):
        """The job's per-epoch metrics in long form: job_id, epoch, split, metric, value (split
        train: loss; val: loss, the validation objective, and each one-step metric; open-loop
        curves as rollout_obs_mse_k<k>)."""
        m = self._request("GET", f"/jobs/{int(job_id)}/metrics")
        rows = []
        for e in m["epochs"]:
            rows.append({"job_id": int(job_id), "epoch": e["epoch"], "split": "train",
                         "metric": "loss", "value": e["loss"]})
            rows.append({"job_id": int(job_id), "epoch": e["epoch"], "split": "val",
                         "metric": "loss", "value": e.get("val_loss")})
            for k, v in e["val"].items():
                values = [(k, v)] if not isinstance(v, list) else \
                    [(f"{k}_k{h + 1}", x) for h, x in enumerate(v)]
                for name, x in values:
                    rows.append({"job_id": int(job_id), "epoch": e["epoch"], "split": "val",
                                 "metric": name, "value": x})
        return _table(rows)

    def latents(self, job_id, split="test"):
        """μ_q along each trajectory of the split: one row per (trajectory, step) with its labels
        and s0 … s<k-1>."""
        data = self._request("GET", f"/jobs/{int(job_id)}/latent", query={"split": split})
        rows = []
        for t in data["trajectories"]:
            for step, state in enumerate(t["states"]):
                row = {"trajectory": t["trajectory"], "split": t["split"], **t.get("labels", {}),
                       "step": step}
                row.update({f"s{i}": x for i, x in enumerate(state)})
                rows.append(row)
        return _table(rows)

    # --- acting -----------------------------------------------------------------------------
    def simulate_dataset(self, name="rope", **simulator):
        """POST /datasets with a simulator record (seed, per_condition, steps, stance)."""
        return self._request("POST", "/datasets", {"name": name, "simulator": simulator})

    def submit(self, dataset_id, name, preset="quick", conditions=None, seeds=None, config=None,
               grid=None):
        """A sweep (POST /sweeps); returns it, with its job ids."""
        body = {"name": name, "dataset_id": int(dataset_id), "preset": preset}
        for key, value in (("conditions", conditions), ("seeds", seeds), ("config", config),
                           ("grid", grid)):
            if value is not None:
                body[key] = value
        return self._request("POST", "/sweeps", body)

    def wait(self, sweep_id, timeout=None, poll=2.0, progress=True, out=sys.stderr):
        """Polls the sweep until none of its jobs is queued or running; prints one progress line
        per change when progress is set. Returns the sweep; TimeoutError after timeout seconds."""
        start, last = time.monotonic(), None
        while True:
            s = self.sweep(sweep_id)
            line = (f"sweep {s['id']}: {s['state']}, {s['counts']['succeeded']}/"
                    f"{s['counts']['total']} jobs done, {100 * s['progress']:.0f}%")
            if progress and line != last:
                print(line, file=out, flush=True)
                last = line
            if s["state"] in _DONE:
                return s
            if timeout is not None and time.monotonic() - start > timeout:
                raise TimeoutError(f"sweep {sweep_id} still {s['state']} after {timeout} s")
            time.sleep(poll)

    def cancel(self, sweep_id):
        return self._request("POST", f"/sweeps/{int(sweep_id)}/cancel")

    def tag(self, sweep_id=None, job_id=None, tags=()):
        """Sets the tags of a sweep or a job (PATCH)."""
        if (sweep_id is None) == (job_id is None):
            raise ValueError("give exactly one of sweep_id and job_id")
        path = f"/sweeps/{int(sweep_id)}" if sweep_id is not None else f"/jobs/{int(job_id)}"
        return self._request("PATCH", path, {"tags": list(tags)})

    def download_checkpoint(self, job_id, path, checkpoint="last"):
        """Writes the job's checkpoint (last or best, docs/formats.md) to path; returns path."""
        payload = self._request("GET", f"/jobs/{int(job_id)}/checkpoint",
                                query={"checkpoint": checkpoint}, raw=True)
        with open(path, "wb") as f:
            f.write(payload)
        return path

    @staticmethod
    def load_model(path):
        """The checkpoint as the torch.nn modules of docs/pytorch.md (needs PyTorch)."""
        import phri_torch  # shipped beside this package

        tensors, metadata = phri_torch.load_safetensors(path)
        return phri_torch.PhriModel(tensors, json.loads(metadata["config"])).eval()
