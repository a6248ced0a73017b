import os

os.environ.setdefault("DRAKE_ALLOW_NETWORK", "none")
os.environ.setdefault("MPLBACKEND", "Agg")
