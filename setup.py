from setuptools import find_packages, setup

setup(
    name="legged_srl",
    version="0.1.0",
    description="SRL: SLIP-model feedforward + PPO feedback for legged robot jumping (MuJoCo Warp / MuJoCo)",
    license="BSD-3-Clause",
    python_requires=">=3.10",
    # deploy/ (the bundle runtime and the shipped bundles) installs beside legged_srl
    packages=find_packages(include=["legged_srl", "legged_srl.*", "deploy"]),
    package_data={"deploy": ["policies/*/*"]},
    # Exact pins: the versions verified together on this project's CI (CPU) and GPU hosts.
    install_requires=[
        "torch==2.13.0",
        "rsl-rl-lib==5.5.1",
        "mujoco==3.17.0",
        "mujoco-warp==3.17.0",
        "warp-lang==1.19.0",
        "numpy==2.4.6",
        "onnx==1.23.2",
        "onnxruntime==1.32.0",
        "pyyaml==6.0.3",
        "tensorboard==2.22.0",
        "matplotlib==3.11.2",
    ],
    # play.py --video: the MP4 writer (imageio-ffmpeg ships its own ffmpeg binary)
    extras_require={"dev": ["pytest==9.2.0"], "video": ["imageio==2.38.1", "imageio-ffmpeg==0.8.1"]},
)
