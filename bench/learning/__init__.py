"""Learning research: the GPU-lending scripts, the analysis scripts and the experiment logs
(model_export/LEARNING.md); kept out of the wheel, run from the repository root as
``python -m bench.learning.NAME``."""
