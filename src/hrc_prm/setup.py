from setuptools import find_packages, setup

package_name = "hrc_prm"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # Scenario YAMLs live inside the Python package so they resolve the same way from the
    # source tree, a symlink install and a normal install.
    package_data={package_name: ["scenarios/*.yaml"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="hrc",
    maintainer_email="hrc@example.com",
    description="UR5e and scene model and a cached joint-space PRM for hrc",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "build_roadmap = hrc_prm.cli:main",
        ],
    },
)
