# live_view: the graph in Foxglove (WebSocket protocol); open config/foxglove/layout.json in Foxglove
# and connect to ws://localhost:8765 (README "See it live").
live_view:
  ros__parameters:
    use_sim_time: true
    host: 127.0.0.1        # 0.0.0.0 to serve other machines
    port: 8765
    max_rate_hz: 30.0      # 3-D scene and gaze updates per second (JSON plots get every message)
