"""Every setting is checked once, before anything runs: a bad value is one line naming the key
(and the file or flag that set it), in `approach-rl status` as in every command."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from approach_rl import config, settings
from approach_rl.cli.main import app
from approach_rl.errors import ApproachRLError, ConfigError
from approach_rl.policy.net import PolicyNet
from approach_rl.policy.reinforce import Batch, update
from approach_rl.sim.config import SimConfig
from typer.testing import CliRunner

runner = CliRunner()

BAD_TOML = [
    # non-finite floats, wherever they sit
    ("[sim]\nr1_success = nan", "approach-rl.toml: [sim] r1_success = nan: expected a finite number"),
    ("[policy.p1]\nentropy_coef = nan", "[policy.p1] entropy_coef = nan: expected a finite number"),
    ("[sim]\ntoo_far_m = nan", "[sim] too_far_m = nan: expected a finite number"),
    ("[sim]\ntoo_far_m = inf", "[sim] too_far_m = inf: expected a finite number"),
    ("[sim.actions]\nFWD = [nan, 0.0]\nL = [0.0, 30.0]\nR = [0.0, -30.0]",
     "[sim.actions] FWD[0] = nan: expected a finite number"),
    ("[sim.user_model.PC]\nthreshold_m = -inf", "[sim.user_model.PC] threshold_m = -inf: expected a finite"),
    # seeds and counts below their minimum, absurd totals
    ("[ar]\nseed = -1", "[ar] seed = -1: expected an integer in [0, inf)"),
    ("[policy.p1]\nseed = -1", "[policy.p1] seed = -1: expected an integer in [0, 8388607]"),
    ("[evaluate]\nseed = 8388608", "a larger seed would repeat a smaller seed's worlds"),
    ("[policy.p2]\nsamples_per_state = 0", "[policy.p2] samples_per_state = 0: expected an integer in [1, inf)"),
    ("[synth]\nparticipants = 0", "[synth] participants = 0: expected an integer in [1, inf)"),
    ("[ar]\nunits = [52, 100000]", "[ar] units[1] = 100000: expected an integer in [1, 4096]"),
    ("[ingest]\nmax_gap_s = -1.0", "[ingest] max_gap_s = -1.0: expected a number in [0, inf)"),
    ("[policy.p1]\nepisodes = 1_000_000_000_000", "episodes = 1000000000000: expected an integer in [1, 10000000000]"),
    # batches that cannot fit in memory
    ("[policy.p1]\nepisodes_per_update = 1_000_000_000",
     "[policy.p1] episodes_per_update = 1000000000: one batch needs at least 3.3 TiB "
     "(1,000,000,000 episodes x 50 steps x 72 bytes), more than the"),
    ("[policy.p2]\ntest_episodes = 9_000_000_000", "[policy.p2] test_episodes = 9000000000: one batch needs"),
    # unknown or misspelt tables and keys
    ("[simulation]\nfov_deg = 50.0", "approach-rl.toml: unknown table(s) simulation (did you mean sim?)"),
    ("[polcy.p1]\nepisodes = 10", "unknown table(s) polcy (did you mean policy?)"),
    ("seed = 3", "seed is a key of [synth], [ar], [policy.p1], [policy.p2], [evaluate]"),
    ("[sim]\nr1_sucess = 1.0", "[sim]: unknown key(s) r1_sucess (did you mean r1_success?)"),
    ("[policy.p1]\nepisods = 10", "unknown key(s) episods (did you mean episodes?)"),
    ("[sim.user_model.pc]\nthreshold_m = 1.0", "[sim.user_model]: unknown activity(s) pc (did you mean PC?)"),
    # settings that only fail together, formerly found at run time
    ("[sim]\ntoo_far_m = 5.0", "[sim] too_far_m = 5.0: expected more than the farthest start, 6.00 m"),
    ("[sim.user_model.Iron]\nstopping_range_m = [1.8, 4.5]",
     "[sim] too_far_m = 7.0: expected more than the farthest start, 7.50 m"),
    ("[sim]\nlast_steps_m = [0.0, 0.3, 0.6, 9.9]", "[sim] last_steps_m = [0.0, 0.3, 0.6, 9.9]: expected steps of at most 3.0 m"),
    ("[sim]\nlast_steps_m = [0.0, 0.6, 0.3]", "[sim]: last_steps_m must increase without repeats"),
    ("[sim]\nlast_steps_m = [-0.3, 0.0]", "[sim] last_steps_m[0] = -0.3: expected a number in [0, inf)"),
    ("[ar]\nwearable_steps = 33", "[ar] wearable_steps: expected a divisor of 1024"),
    # a config file (perhaps someone else's) does not choose a remote cluster this process trusts
    ("[ar]\ngrid_address = \"203.0.113.5:6379\"", "[ar] grid_address: expected \"\" or \"auto\" in a config file"),
]


def _one_line_error(result, message: str) -> None:
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)


@pytest.mark.parametrize(("toml", "message"), BAD_TOML, ids=[m for _, m in BAD_TOML])
def test_status_refuses_bad_settings_in_one_line(in_tmp, toml, message):
    (in_tmp / "approach-rl.toml").write_text(toml + "\n")
    _one_line_error(runner.invoke(app, ["status"]), message)


def test_run_refuses_before_any_stage_runs(in_tmp):
    (in_tmp / "approach-rl.toml").write_text("[sim]\nr1_success = nan\n")
    _one_line_error(runner.invoke(app, ["run", "--quick"]), "[sim] r1_success = nan")
    assert not (in_tmp / "data").exists() and not (in_tmp / "models").exists()


@pytest.mark.parametrize(("args", "message"), [
    (["train-policy", "p1", "--seed", "-1"], "--seed -1: [policy.p1] seed = -1: expected an integer in [0, 8388607]"),
    (["train-policy", "p2", "--episodes-per-update", "1000000000"],
     "--episodes-per-update 1000000000: [policy.p2] episodes_per_update = 1000000000: one batch needs at least"),
    (["train-policy", "p1", "--episodes", "0"], "--episodes 0: [policy.p1] episodes = 0: expected an integer in [1, "),
    (["ingest", "--wearable-stride", "0"], "--wearable-stride 0: [ingest] wearable_stride_samples = 0: expected an integer"),
    (["evaluate", "--seed", "-2"], "--seed -2: [evaluate] seed = -2"),
    # nan equals no value, so the flag is not found: the layer is named
    (["synth", "--minutes", "nan"], "command line: [synth] minutes = nan: expected a finite number"),
    # two flags given the same value: which one set the key is not guessed
    (["train-ar", "--folds", "1", "--patience", "1"], "command line: [ar] folds = 1: expected an integer in [2, inf)"),
])
def test_flags_go_through_the_same_checks_and_errors_name_the_flag(in_tmp, args, message):
    _one_line_error(runner.invoke(app, args), message)
    assert not (in_tmp / "data").exists()


def test_the_error_names_who_set_the_key(in_tmp):
    (in_tmp / "approach-rl.toml").write_text("[policy.p1]\nseed = -1\n")
    with pytest.raises(ConfigError, match=r"^approach-rl.toml: \[policy\.p1\] seed = -1"):
        settings.load()
    with pytest.raises(ConfigError, match=r"^command line: \[policy\.p1\] seed = -5"):
        settings.load(policy={"p1": {"seed": -5}})
    assert settings.load(policy={"p1": {"seed": 4}}).policy.p1.seed == 4  # the flag wins


def test_configs_made_in_code_are_checked_too():
    with pytest.raises(ConfigError, match=r"r1_success = nan: expected a finite number"):
        SimConfig(r1_success=float("nan"))
    with pytest.raises(ValueError, match=r"too_far_m = inf"):  # still a ValueError for library code
        SimConfig(too_far_m=float("inf"))


def test_the_defaults_and_quick_pass():
    settings.load(None)
    settings.load(None, quick=True)
    config.check_fields(SimConfig())


def test_a_non_finite_weight_stops_training():
    """A finite loss whose step overflows float32 (huge return weights, huge lr): the old
    check, on the loss only, let the inf weights through into the model file."""
    torch.manual_seed(0)
    net = PolicyNet(3)
    rng = np.random.default_rng(0)
    batch = Batch(obs=rng.normal(size=(64, 12)).astype(np.float32), actions=rng.integers(0, 3, 64),
                  weights=np.full(64, 1e10))
    with pytest.raises(ApproachRLError, match="a weight is not finite after the update"):
        # SGD, whose step is not normalised: lr 1e30 overflows where Adam's step stays ~lr
        update(net, torch.optim.SGD(net.parameters(), lr=1e30), batch, lr=1e30, entropy_coef=0.0)


def test_a_remote_cluster_may_be_named_on_the_command_line(in_tmp):
    (in_tmp / "approach-rl.toml").write_text('[ar]\ngrid_address = "auto"\n')
    assert settings.load().ar.grid_address == "auto"
    assert settings.load(ar={"grid_address": "203.0.113.5:6379"}).ar.grid_address == "203.0.113.5:6379"


def test_bf16_autocast_is_probed_before_any_stage_runs(in_tmp, monkeypatch):
    # oneDNN on a CPU without bf16 instructions has no bf16 LSTM: train-ar used to stop with a
    # traceback at its first batch, after synth and ingest had run
    from approach_rl.ar import train as ar_train

    (in_tmp / "approach-rl.toml").write_text("[ar]\nautocast_bf16 = true\ndevice = \"cpu\"\n")
    seen = []

    def fails(model, device):
        seen.append((model, device.type))
        return "could not create a primitive descriptor for the LSTM forward propagation primitive"

    monkeypatch.setattr(ar_train, "bf16_fails", fails)
    res = CliRunner().invoke(app, ["run", "--quick"])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert "[ar] autocast_bf16 = true: expected false on this machine" in " ".join(res.output.split())
    assert seen == [("lstm", "cpu")] and not (in_tmp / "data" / "raw").exists()
    # a command that trains no recognizer is not refused for it (a project from a GPU box)
    assert CliRunner().invoke(app, ["status"]).exit_code == 0
    assert CliRunner().invoke(app, ["run", "--quick", "--until", "ingest"]).exit_code == 0
    monkeypatch.setattr(ar_train, "bf16_fails", lambda model, device: None)
    ar_train.check_machine(settings.load().ar)


def test_bf16_probe_agrees_with_training_the_real_recognizer():
    # the probe is two small layers; what it must predict is whether train-ar's own net trains
    from approach_rl import ACTIVITIES
    from approach_rl.ar import train as ar_train
    from approach_rl.ar.model import ArNet

    cpu = torch.device("cpu")
    why = ar_train.bf16_fails("lstm", cpu)
    net = ArNet(96, (52, 46), len(ACTIVITIES))
    try:
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = net(torch.zeros(4, 32, 96))
        out.float().sum().backward()
        works = True
    except RuntimeError:
        works = False
    assert (why is None) == works and (why is None or "\n" not in why)


def test_reordered_activities_are_refused_up_front(in_tmp):
    (in_tmp / "approach-rl.toml").write_text(
        '[ingest]\nactivities = ["Phone", "PC", "TV", "Coffee", "Iron", "Couch"]\n')
    res = CliRunner().invoke(app, ["status"])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert "[ingest] activities" in res.output and "by position" in res.output
    # another label set is the user's own (recognizers only); the simulation refuses its cache
    (in_tmp / "approach-rl.toml").write_text('[ingest]\nactivities = ["walk", "sit", "stand"]\n')
    assert settings.load().ingest.activities == ("walk", "sit", "stand")


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_cuda_is_refused_before_synth_runs(in_tmp):
    (in_tmp / "approach-rl.toml").write_text('[ar]\ndevice = "cuda"\n')
    res = CliRunner().invoke(app, ["run", "--quick"])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert '[ar] device = "cuda": expected "cpu" or "auto" on this machine' in " ".join(res.output.split())
    assert not (in_tmp / "data" / "raw").exists()
    assert CliRunner().invoke(app, ["status"]).exit_code == 0


def test_more_grouped_folds_than_demo_participants_is_refused_before_synth(in_tmp):
    # synth and ingest used to run, then train-ar refused the folds
    (in_tmp / "approach-rl.toml").write_text("[synth]\nparticipants = 3\n[ar]\nfolds = 5\n")
    res = CliRunner().invoke(app, ["run"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "[synth] participants = 3: expected at least [ar] folds = 5" in " ".join(res.output.split())
    assert not (in_tmp / "data" / "raw").exists()


def test_recording_distances_the_demo_cannot_meet_are_refused_before_synth(in_tmp):
    # derive-ranges used to refuse the demo's 1.5 m rows after synth, ingest and train-ar
    (in_tmp / "approach-rl.toml").write_text("[sim]\nnear_recording_m = 1.0\n")
    res = CliRunner().invoke(app, ["run", "--quick"])
    out = " ".join(res.output.split())
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "[sim] near_recording_m = 1.0: expected 1.5 and 2.5 m to hold the demo's recordings" in out, out
    assert not (in_tmp / "data" / "raw").exists()
    # stopped before train-ar, the run does not check those keys
    assert CliRunner().invoke(app, ["run", "--quick", "--until", "ingest"]).exit_code == 0


def test_a_bad_disengagement_row_of_users_data_stops_run_before_ingest(in_tmp):
    raw = in_tmp / "data" / "raw"
    raw.mkdir(parents=True)
    (raw / "manifest.csv").write_text("participant,activity,modality,path\np1,PC,wearable,p1/ACC.csv\n")
    (raw / "disengagement.csv").write_text("participant,activity,distance_m,disengagement\n"
                                          "p1,PC,1.5,20\np1,PC,3.4,30\n")
    res = CliRunner().invoke(app, ["run"])
    out = " ".join(res.output.split())
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "disengagement.csv:3: expected distance_m within 0.25 m of [sim] near_recording_m" in out, out
    assert not (in_tmp / "data" / "processed").exists()
