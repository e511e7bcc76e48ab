"""The operator's screen view as an image: PyBullet's TinyRenderer through the scene's viewer
camera (gaze_intent_core.imitation.camera.ViewCamera: the same camera as the AoI analysis,
the operator model and the operator video, so a gaze direction maps into the image).

`OperatorView.frame()` gives the RGB image and its JPEG bytes; the messages are built in
world.messages (view_image_msg, view_info_msg).
"""
# re-exported: the world's users take the codec from here
from gaze_intent_core.imitation.camera import ViewCamera, decode_jpeg, encode_jpeg  # noqa: F401

VIEW_FRAME = "viewer_optical"


class OperatorView:
    """Renders the operator's screen of a GripperWorld at a fixed size (TinyRenderer, CPU)."""

    def __init__(self, world, width=160, height=120, quality=90):
        if not 1 <= int(quality) <= 100:
            raise ValueError("JPEG quality must be in 1..100, got %r" % (quality,))
        self.world = world
        self.width, self.height, self.quality = int(width), int(height), int(quality)
        self.camera = ViewCamera.from_scene(world.scene, self.width, self.height)

    def frame(self):
        """(RGB uint8 (height, width, 3), JPEG bytes) of the world as it is now."""
        if self.camera.position != tuple(float(v) for v in self.world.scene.viewer_position):
            # a reset to another scene moves the viewer
            self.camera = ViewCamera.from_scene(self.world.scene, self.width, self.height)
        rgb = self.world.render(self.width, self.height)
        return rgb, encode_jpeg(rgb, self.quality)
