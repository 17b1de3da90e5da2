"""ament_python package: works with `pip install -e .` (our venv) and with colcon on ROS 2 Jazzy."""
from setuptools import find_packages, setup

PACKAGE = "rgg_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    include_package_data=True,
    package_data={"rgg_ros": ["models/*/*.json", "models/*/*.safetensors"], "sim_bridge": ["envs/*.json", "policies/*/*.json", "policies/*/*.safetensors", "policies/*/*.npz"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", ["config/planner.yaml"]),
        (f"share/{PACKAGE}/launch", ["launch/rgg.launch.py"]),
        (f"share/{PACKAGE}/rviz", ["rviz/rgg.rviz"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="rgg_ros developers",
    maintainer_email="dev@rgg-ros.local",
    description="Diffuser + Restoration Gap Guidance planning node and headless simulation bridge",
    license="MIT",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "rgg = rgg_ros.cli.main:main",
            "planner_node = rgg_ros.nodes.planner_node:main",
            "sim_bridge_node = sim_bridge.nodes.sim_bridge_node:main",
        ],
        # planning methods outside the product's table, loaded by name (rgg_ros.methods.registry)
        "rgg_ros.methods": [
            "dg = rgg_ros.research.discriminator_method:SPEC",
        ],
    },
)
