"""Policy bundles (policy.onnx + deploy.yaml), the torch-free runtime, and the shipped bundles."""
import os

POLICIES_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "policies")
