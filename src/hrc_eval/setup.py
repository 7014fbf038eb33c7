from setuptools import find_packages, setup

package_name = "hrc_eval"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="hrc developers",
    maintainer_email="hrc@example.org",
    description="Measuring hrc runs: the headless experiment runner, offline evaluation of bags, component replay.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "run_experiments = hrc_eval.experiments:main",
            "evaluate = hrc_eval.evaluate:main",
            "replay_components = hrc_eval.replay_components:main",
        ],
    },
)
