from setuptools import find_packages, setup

package_name = "gaze_intent_nodes"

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
    maintainer="Gaze Intent Maintainers",
    maintainer_email="maintainers@gaze-intent.example.org",
    description=open("package.xml").read().split("<description>")[1].split("</description>")[0],
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "eye_tracker = gaze_intent_nodes.nodes.eye_tracker:main",
            "arbitration = gaze_intent_nodes.nodes.arbitration:main",
            "bag_recorder = gaze_intent_nodes.nodes.bag_recorder:main",
            "bag_player = gaze_intent_nodes.nodes.bag_player:main",
            "intent_estimator = gaze_intent_nodes.nodes.intent_estimator:main",
            "live_view = gaze_intent_nodes.nodes.live_view:main",
            "gaze_follower = gaze_intent_nodes.nodes.gaze_follower:main",
            "imitation_policy = gaze_intent_nodes.nodes.imitation_policy:main",
        ],
    },
)
