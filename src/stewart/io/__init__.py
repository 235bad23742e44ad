"""Writing results: tables (CSV, Parquet, MATLAB), summaries, atomic output folders."""

from .output import FORMATS, atomic_output_dir, write_summary, write_table

__all__ = ["FORMATS", "atomic_output_dir", "write_summary", "write_table"]
