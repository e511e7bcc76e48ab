from setuptools import find_packages, setup

package_name = "teleop_sim_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"teleop_sim_node": ["world/assets/*.urdf"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Gaze Intent Maintainers",
    maintainer_email="maintainers@gaze-intent.example.org",
    description=open("package.xml").read().split("<description>")[1].split("</description>")[0],
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gripper_world = teleop_sim_node.nodes.gripper_world:main",
            "synthetic_operator = teleop_sim_node.nodes.synthetic_operator:main",
            "vr_teleop = teleop_sim_node.nodes.vr_teleop:main",
        ],
    },
)
