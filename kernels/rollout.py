"""Per-plan and per-step kernels: start states broadcast to the worlds, ctrl from dense targets, state recording."""
import warp as wp


@wp.kernel
def broadcast_state(
    src_qpos: wp.array2d(dtype=wp.float32),
    src_qvel: wp.array2d(dtype=wp.float32),
    src_act: wp.array2d(dtype=wp.float32),
    src_warmstart: wp.array2d(dtype=wp.float32),
    src_time: wp.array(dtype=wp.float32),
    group: int,
    qpos: wp.array2d(dtype=wp.float32),
    qvel: wp.array2d(dtype=wp.float32),
    act: wp.array2d(dtype=wp.float32),
    qacc_warmstart: wp.array2d(dtype=wp.float32),
    time: wp.array(dtype=wp.float32),
    overflow: wp.array(dtype=wp.int32),
):
    """One thread per world: copy its start state (row w // group of the sources: a batch of episodes, each
    with ``group`` rollouts) into it and clear its overflow flags."""
    w = wp.tid()
    e = w // group
    for i in range(src_qpos.shape[1]):
        qpos[w, i] = src_qpos[e, i]
    for i in range(src_qvel.shape[1]):
        qvel[w, i] = src_qvel[e, i]
        qacc_warmstart[w, i] = src_warmstart[e, i]
    for i in range(src_act.shape[1]):
        act[w, i] = src_act[e, i]
    time[w] = src_time[0]
    overflow[w] = 0


@wp.kernel
def write_ctrl(targets: wp.array3d(dtype=wp.float32), step: int, ctrl: wp.array2d(dtype=wp.float32)):
    """ctrl[w, j] = targets[w, step, j]: the PD actuators' set-point for this physics step."""
    w, j = wp.tid()
    ctrl[w, j] = targets[w, step, j]


@wp.kernel
def record_state(
    qpos: wp.array2d(dtype=wp.float32),
    qvel: wp.array2d(dtype=wp.float32),
    step: int,
    out_qpos: wp.array3d(dtype=wp.float32),
    out_qvel: wp.array3d(dtype=wp.float32),
):
    """Store the state after this step into the [N, T, .] feature buffers torch reads zero-copy."""
    w, i = wp.tid()
    if i < qpos.shape[1]:
        out_qpos[w, step, i] = qpos[w, i]
    if i < qvel.shape[1]:
        out_qvel[w, step, i] = qvel[w, i]
