# Node `bag_player`: replays a bag with its timing. Set the bag on the command line:
#   scripts/bag_player.sh --ros-args -p bag:=bags/session_X
/**:
  ros__parameters:
    use_sim_time: false    # the player owns time: it publishes /clock from the bag
    bag: ""                # required: -p bag:=bags/NAME
    rate: 1.0
    publish_clock: true
    loop: false
