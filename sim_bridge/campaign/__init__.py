"""Campaigns: many runs of one scenario with its knobs varied, on Dask workers, into one Parquet table.

``spec`` reads a campaign file; ``work`` flies a chunk of runs (what a worker does); ``table``
keeps the finished runs on disk as they come (Parquet parts, then one table); ``run`` drives
the workers; ``report`` writes the summary, the replay files and the figures.
"""
