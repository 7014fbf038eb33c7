from glob import glob

from setuptools import find_packages, setup

PACKAGE = "hrc_sim"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "README.md"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="hrc developers",
    maintainer_email="hrc@example.org",
    description="pybullet world and simulated human for hrc, as cores and ROS 2 nodes",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "world = hrc_sim.world_node:main",
            "human = hrc_sim.human_node:main",
            "render_episode = hrc_sim.render:main",
        ],
    },
)
