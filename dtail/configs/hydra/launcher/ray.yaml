# Run multirun sweeps on a Ray cluster: `dtail -m ... hydra/launcher=ray` (pip install
# 'dtail[ray]'; every node needs dtail installed — docs/cluster.md).
_target_: hydra_plugins.dtail_ray_launcher._launcher.RayLauncher
# host:port of a running head (`ray start --head`), ray://host:10001 (Ray Client), auto or
# local; null: $RAY_ADDRESS, and without it a local Ray started for the sweep.
address: null
# fail, naming the address, when it does not answer within this many seconds
connect_timeout_s: 15
# fail when ray.init has not connected within this many seconds (an address that answers
# but is no Ray head would keep it retrying)
init_timeout_s: 120
# extra ray.init arguments, e.g. runtime_env: {pip: [/shared/dtail-0.1.0-cp311-abi3-....whl]}
init: {}
# ray.remote options of each job (each job is one Ray task)
remote:
  num_cpus: 1
# environment variables copied from the client into each job (when set there)
env_vars: [DTAIL_CACHE]
# run each job in the client's working directory when that path exists on the worker's node
chdir_to_client_cwd: true
# disconnect from Ray when the sweep ends
shutdown: true
