"""Monte-Carlo campaigns: the runner, run files, report, and the local and Dask executors."""
