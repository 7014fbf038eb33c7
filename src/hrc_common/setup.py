from setuptools import find_packages, setup

PACKAGE = "hrc_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml", "README.md"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="hrc developers",
    maintainer_email="hrc@example.org",
    description="Node plumbing every hrc node shares: the process lifecycle and the episode readiness handshake",
    license="Apache-2.0",
)
