"""pcan-service: LiDAR place recognition (PCAN) served with ONNX Runtime + faiss."""

__version__ = "0.1.0"
