"""Campaigns: Monte Carlo robustness and gain sweeps over scenario fields, run on local worker
processes or a Dask cluster, stored as a resumable Parquet dataset (``stewart sweep``).

Modules: :mod:`.spec` (the campaign file and its semantics), :mod:`.expand` (runs and their ids),
:mod:`.execute` (the run function and the row's columns), :mod:`.store` (the dataset),
:mod:`.batches` (schedulers, batches, resume), :mod:`.summary` (tables and figures).
The names below are imported on first use, so that ``stewart --help`` stays fast. The run list of
a campaign is ``stewart.campaign.expand.expand(load_campaign(path))`` (``expand`` is also the module).

"""

from importlib import import_module

_WHERE = {"Campaign": "expand", "RunSpec": "expand", "load_campaign": "expand",
          "run_campaign": "batches", "CampaignSpec": "spec", "load_campaign_spec": "spec",
          "read_runs": "store", "read_manifest": "store", "summarize": "summary"}

__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
