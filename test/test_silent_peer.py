"""A lockstep node whose peer never answers says so, naming the peer, within seconds."""

from __future__ import annotations

from support.processes import LoggedProcess, logs

# Start-up and discovery (a few s idle, far more on 2 busy cores) + peer_timeout (1 s): a bound
# on the report, generous for a loaded machine; the report itself comes 1 s after the wait began.
REPORT_WITHIN_S = 60.0


def test_missing_guidance_is_named_by_the_pd_and_the_simulator(ros_env, ros_executable,
                                                               repo_root):
    config = str(repo_root / 'config/paper_mission.yaml')
    common = ['--ros-args', '--params-file', config, '-p', 'peer_timeout:=1.0']
    started = []
    try:
        for package, node in (('waypoint_manager', 'waypoint_manager_node'),
                              ('smc_guidance', 'attitude_pd_node')):
            started.append(LoggedProcess(node, [ros_executable(package, node), *common,
                                                '-p', f'{node}:peer_timeout:=1.0'], ros_env))
        sim = LoggedProcess('quad_sim_node', [
            ros_executable('quad_sim', 'quad_sim_node'), *common,
            '-p', 'quad_sim_node:peer_timeout:=1.0',
            '-p', 'quad_sim_node:wait_for_nodes:=[waypoint_manager_node, attitude_pd_node]'],
            ros_env)
        started.append(sim)
        pd = started[1]
        assert pd.wait_for_line('(is smc_guidance_node running?)', REPORT_WITHIN_S), \
            logs(*started)
        assert sim.wait_for_line('(is attitude_pd_node running?)', REPORT_WITHIN_S), \
            logs(*started)
        assert 'stamped 0.00 s' in pd.log  # the very first tick: nothing ever came
        assert sim.proc.poll() is None     # it reports and keeps waiting, it does not crash
    finally:
        for process in started:
            if process.interrupt(10) is None:
                process.kill()
