from glob import glob

from setuptools import find_packages, setup

PACKAGE = "hrc_belief"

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
    description="Human goal inference (MaxEnt IOC) and the belief_tracker node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "belief_tracker = hrc_belief.belief_node:main",
            "evaluate_belief = hrc_belief.evaluate_belief:main",
            "calibrate_belief = hrc_belief.calibrate:main",
        ],
    },
)
