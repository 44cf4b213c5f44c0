"""What a run logs: TensorBoard and CSV scalars, hyperparameters, the final-episode animation."""

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from marine_rl.experiment import Experiment

SMOKE = {"frames": 640, "num_envs": 8, "eval_interval": 640, "eval_episodes": 16}


def test_csv_and_tensorboard_get_the_same_scalars_and_the_animation_is_written(tmp_path):
    experiment = {**SMOKE, "final_eval_episodes": 16, "progress": False}
    experiment.update(loggers=["tensorboard", "csv"], log_animation=True)
    raw = {"scenario": {"name": "collision"}, "algo": {"name": "maddpg"}, "experiment": experiment}
    summary = Experiment(raw, tmp_path).run()
    events = EventAccumulator(str(tmp_path / "tb"), size_guidance={"scalars": 0})
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"train/episode_return", "train/group_return/ships", "eval/success_rate"} <= tags
    assert {f"eval/success_by_encounter/{k}/rate" for k in summary["success_by_encounter"]} <= tags
    assert "final/episode" in events.Tags()["images"]
    csv_row = (tmp_path / "csv" / "scalars" / "eval" / "success_rate.csv").read_text()
    frames, value = csv_row.strip().split(",")[:2]
    assert int(frames) == 640 and float(value) == events.Scalars("eval/success_rate")[0].value
    assert "seed: 0" in (tmp_path / "csv" / "texts" / "hparams0.txt").read_text()
    assert (tmp_path / "final_episode.gif").stat().st_size > 1000
