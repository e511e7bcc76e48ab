# One object of the pick-and-place scene as the world (or a scene-understanding
# module on hardware) reports it. Poses are in the world frame of the enclosing
# SceneState header (REP-103: metres, quaternion x y z w).

# kind: what role the object plays for intention estimation (paper §3.3 AoIs)
uint8 KIND_PICKABLE=0       # a cylinder that can be picked (AoIs a_0..a_{n-1})
uint8 KIND_PLACE_TARGET=1   # a place position on the table (AoIs b_0..b_{m-1})
uint8 KIND_EFFECTOR=2       # the robot gripper (AoI R)
uint8 KIND_STATIC=3         # scenery (table); occludes but is not an AoI

# shape: how `dimensions` is read; the AoI analysis builds its triangle mesh from it
uint8 SHAPE_CYLINDER=0      # dimensions = [radius, radius, height], axis = local z, origin at the centre
uint8 SHAPE_BOX=1           # dimensions = [size_x, size_y, size_z], origin at the centre
uint8 SHAPE_DISK=2          # a flat cylinder: [radius, radius, thickness]
uint8 SHAPE_MESH=3          # mesh_vertices / mesh_triangles below, in the object frame

string name                 # unique in the scene, e.g. "cylinder_0", "place_1", "gripper"
uint8 kind                  # KIND_*
uint32 index                # index within its kind: i of a_i, j of b_j; 0 for the effector
geometry_msgs/Pose pose     # object frame in the world frame
uint8 shape                 # SHAPE_*
float64[3] dimensions       # metres, see SHAPE_*
std_msgs/ColorRGBA color    # RGBA in [0, 1]
bool visible                # false: not drawn on the operator's screen (e.g. a place position without its disk)
float64[] mesh_vertices     # SHAPE_MESH only: x y z triples in metres, object frame
uint32[] mesh_triangles     # SHAPE_MESH only: vertex index triples, counter-clockwise seen from outside
