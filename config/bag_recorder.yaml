# Node `bag_recorder`: every topic of the bag schema into a new MCAP bag.
/**:
  ros__parameters:
    use_sim_time: true     # bag timestamps in sim time, like the stamps in the messages
    output: ""             # "" = bags/session_<date>_<time>
    bag_dir: "bags"
    storage: "mcap"        # or sqlite3
    flush_interval_s: 1.0  # a SIGKILL loses at most this much (then: python -m gaze_intent_nodes.bag.recover BAG)
    participant: ""
