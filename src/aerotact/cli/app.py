"""The typer application: the root, the verb groups and every command, registered in one
place. Each verb lives in its group's module and imports what is heavy inside its function,
so ``aerotact --help`` stays fast."""

from __future__ import annotations

import typer

from aerotact import __version__
from aerotact.cli import (bench, demo, experiment, faults, flight, force, gelsight, hil, hw, hw_mavlink, logs, sweep,
                          texture)
from aerotact.cli.common import OneLineErrors
from aerotact.cli.config import config_verb

__all__ = ["app", "main"]

app = typer.Typer(
    cls=OneLineErrors,
    add_completion=False,
    rich_markup_mode=None,
    no_args_is_help=True,
    help="aerotact: aerial interaction with tactile sensing (fully-actuated hexarotor + GelSight).",
)
dataset_app = typer.Typer(no_args_is_help=True, help="Generate datasets (simulated rigs) or import real recordings.")
train_app = typer.Typer(no_args_is_help=True, help="Train models on a dataset.")
eval_app = typer.Typer(no_args_is_help=True, help="Evaluate models on a dataset's test split.")
experiment_app = typer.Typer(no_args_is_help=True, help="The paper's experiments.")
export_app = typer.Typer(no_args_is_help=True, help="Convert flight logs for other tools (ROS 2).")


@app.callback(invoke_without_command=True)
def _root(
    version: bool = typer.Option(False, "--version", help="Print the version and exit."),
) -> None:
    if version:
        typer.echo(__version__)
        raise typer.Exit()


app.command("vehicle")(flight.vehicle)
app.command("scenarios")(flight.scenarios)
app.command("fly")(flight.fly)
app.command("scene")(flight.scene)
app.command("config")(config_verb)
app.command("render")(gelsight.render)
app.command("track")(gelsight.track)
app.command("classify")(texture.classify)

app.add_typer(dataset_app, name="dataset")
dataset_app.command("force")(force.dataset_force)
dataset_app.command("force-import")(force.dataset_force_import)
dataset_app.command("texture")(texture.dataset_texture)

app.add_typer(train_app, name="train")
train_app.command("force")(force.train_force)
train_app.command("texture")(texture.train_texture)

app.add_typer(eval_app, name="eval")
eval_app.command("force")(force.eval_force)
eval_app.command("texture")(texture.eval_texture)

app.add_typer(experiment_app, name="experiment")
experiment_app.command("force-tracking")(experiment.experiment_force_tracking)
experiment_app.command("texture-tour")(experiment.experiment_texture_tour)
experiment_app.command("faults")(faults.experiment_faults)

app.command("replay")(logs.replay)
app.add_typer(export_app, name="export")
export_app.command("ros2")(logs.export_ros2)
app.command("demo")(demo.demo)
app.command("bench")(bench.bench)
app.command("sweep")(sweep.sweep)

app.add_typer(hw.hw_app, name="hw")
hw.hw_app.command("camera")(hw.camera)
hw.hw_app.command("netft")(hw.netft)
hw.hw_app.command("mavlink")(hw_mavlink.hw_mavlink)
hw.hw_app.command("autopilot")(hw_mavlink.hw_autopilot)
hw.hw_app.command("push")(hil.hw_push)
app.add_typer(hil.hil_app, name="hil")
hil.hil_app.command("push")(hil.hil_push)


def main() -> None:
    """The ``aerotact`` console script."""
    app()
