from glob import glob

from setuptools import find_packages, setup

PACKAGE = "hrc_bag"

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
    description="rosbag2-compatible MCAP bags for hrc: the bag reader and writer, the recorder and the player",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "record = hrc_bag.record_node:main",
            "play = hrc_bag.play_node:main",
        ],
    },
)
