from setuptools import find_packages, setup

package_name = "hydraulic_msgs_py"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml", "README.md"]),
    ],
    # numpy only for the vectorised series codecs (cdr.*_many, imported there)
    install_requires=["setuptools", "numpy"],
    zip_safe=True,
    maintainer="Hydraulic twin maintainers",
    maintainer_email="hydraulic-twin@example.com",
    description="Topic contract of the hydraulic rig twin (common_interfaces types only).",
    license="Apache-2.0",
)
