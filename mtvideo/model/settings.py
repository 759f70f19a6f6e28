"""The training stages' hyperparameters, apart from the training code so that the ``train``
command's options can be built without importing torch."""

from __future__ import annotations

from dataclasses import asdict, dataclass

STAGES = ("localizer", "predictor", "joint")


@dataclass(frozen=True)
class TrainSettings:
    """Hyperparameters of one stage (defaults: :data:`STAGE_DEFAULTS`).

    ``lr`` is the learning rate of the module the stage trains (the predictor in ``joint``);
    ``lr_localizer`` that of the localizer in ``joint``. ``target`` is what the predictor learns
    to reach: ``estimated`` (the localizer's own estimate of the future steps, the paper's choice
    for T) or ``truth`` (the true future, always used in ``joint``, where an estimated target
    would let the localizer make the future easy instead of right).

    ``clean_fraction`` (stages T and LT): the share of each batch whose predictor input is the
    true observed track instead of the localizer's estimate, with the true future as target
    (only sequences whose 4 observed steps all have a true position qualify). A predictor that
    only ever saw estimates learns to distrust the motion it is shown and falls behind on clean
    tracks; mixing clean tracks in lets it tell the two apart from the input.

    ``keypoint_rule`` (stages L and LT): the pipeline's keypoint rule in training, as a
    comma-separated list of pose backends (``openpifpaf``, ``yolo``) or confidence thresholds.
    Each training sequence draws one entry per batch (uniformly; each validation sequence one,
    fixed) and its keypoints under that backend's ``model_keypoint_threshold`` are zeroed, as
    ``mtvideo process`` zeroes them before the localizer. Empty: the keypoints as stored.

    ``occlude_fraction`` (stages L and LT): the share of training sequences whose lower body is
    hidden over a random run of steps (every keypoint below a random line across the skeleton
    made missing), as parked cars and other people hide it in real footage; the simulator
    occludes 8 % of its sequences, a third of them from below.

    ``sparse_fraction`` (stages L and LT): the share of training sequences cut to their 1-8 most
    confident keypoints in every step, as the confidence rule leaves a faint person (the
    simulator's people keep at least five; KITTI's OpenPifpaf detections keep 1-8 in 9 % of
    its instances, where a localizer that never saw so few answers wildly).
    """

    epochs: int = 200
    batch_size: int = 512
    lr: float = 2e-3
    lr_localizer: float = 1e-5
    lambda_dir: float = 0.05
    min_displacement: float = 0.1
    w_loc: float = 1.0
    w_traj: float = 1.0
    max_grad_norm: float = 1.0
    target: str = "estimated"
    clean_fraction: float = 0.0
    keypoint_rule: str = ""
    occlude_fraction: float = 0.0
    sparse_fraction: float = 0.0
    seed: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


STAGE_DEFAULTS = {
    "localizer": TrainSettings(),
    "predictor": TrainSettings(epochs=50, batch_size=32, lr=1e-4),
    "joint": TrainSettings(epochs=50, batch_size=32, lr=8e-5, lr_localizer=1e-5, target="truth"),
}
