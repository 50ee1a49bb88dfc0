from glob import glob

from setuptools import find_packages, setup

PACKAGE = "gmam_planner"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["gmam_planner", "gmam_planner.*", "gmam_msgs_py", "gmam_msgs_py.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.xml")),
    ],
    package_data={"gmam_msgs_py": ["gmam_msgs/msg/*.msg", "gmam_msgs/srv/*.srv",
                                   "gmam_msgs/action/*.action"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="gmam_planner developers",
    maintainer_email="gmam@example.com",
    description="Prehensile multi-arm manipulation planning service (G_MAM, Dobson & Bekris 2015).",
    license="BSD-3-Clause",
    python_requires=">=3.11",
    entry_points={
        "console_scripts": [
            "gmam = gmam_planner.cli.main:main",
            "graph_node = gmam_planner.ros.graph_node:main",
            "preprocessing_node = gmam_planner.ros.preprocessing_node:main",
            "planner_node = gmam_planner.ros.planner_node:main",
        ],
    },
)
