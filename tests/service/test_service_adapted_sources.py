"""Contacts that adapt: /adapt's sources join the task's supporting set in the new version,
travel in its bundle and in a saved copy, and switch with its weights on activation and rollback."""

import numpy as np
import pytest

from biadapt.observation import backproject
from client import BadRequestError, InteractionRecord, explicit_source, observed_source
from contract.bundle import SUPPORT_FILES
from service.store import VersionStore

from service_helpers import TASK, observation


def _successful_contact(category: str, seed: int):
    """A robot's view of an object and two observed points as its grips (as a success)."""
    obs = observation(category, seed=seed, angle=0.1 * seed)
    return obs.robot_view(), obs.points[0], obs.points[len(obs.points) // 2]


def _sources(n: int, first_seed: int = 10):
    out = []
    for i in range(n):
        view, p1, p2 = _successful_contact("syn-pliers", first_seed + i)
        out.append(explicit_source(**observed_source(view, p1, p2), source_id=f"trial{i}"))
    return out


def _mapped_from(client, version: str | None = None) -> set[str]:
    result = client.map_observation(observation("syn-pliers", seed=1), TASK, k=16)
    if version is not None:
        assert result.version == version
    return {p.source_id for p in result.pairs}


def test_observed_source_crops_the_object_and_keeps_its_geometry():
    view, p1, p2 = _successful_contact("syn-pliers", 4)
    crop = observed_source(view, p1, p2, margin=4, align=8)
    assert crop["rgb"].shape[:2] == crop["mask"].shape == crop["depth"].shape
    assert crop["mask"].sum() == view.mask.sum(), "the whole object is inside the crop"
    assert crop["mask"].size < view.mask.size
    for uv, p in ((crop["uv1"], p1), (crop["uv2"], p2)):
        assert crop["mask"][uv[1], uv[0]] == 1
        back = backproject(uv[None], crop["depth"], crop["intrinsics"], view.cam_to_world)[0]
        assert np.linalg.norm(back - p) < 0.02, "the contact pixel back-projects onto the contact"


def test_adapted_sources_switch_with_the_version(client, cloud, server):
    a = client.propose(cloud, TASK, n_samples=4, top_k=1).actions[0]
    trial = [InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, True)]
    assert _mapped_from(client, "v1") == {"src"}
    try:
        done = client.wait_adapt(
            client.adapt("syn-pliers", TASK, trial, steps=0, name="contacts", sources=_sources(2)).job_id, timeout=120
        )
        assert done.activated and client.checkpoint("contacts").checkpoint.meta["added_sources"] == 2
        added = _mapped_from(client, "contacts") - {"src"}
        assert added and all(s.startswith("syn-pliers:") for s in added), added
        assert (server.settings.checkpoint_dir / "versions" / "contacts" / "support" / "images.npz").is_file()

        # a further round inherits them
        done = client.wait_adapt(
            client.adapt("syn-pliers", TASK, trial, steps=1, name="contacts2", sources=_sources(1, 30)).job_id,
            timeout=120,
        )
        assert client.checkpoint("contacts2").checkpoint.meta["added_sources"] == 3

        # a saved copy of the active version keeps them
        mapped2 = _mapped_from(client, "contacts2")
        saved = client.save_checkpoint("contacts-saved", TASK).checkpoint
        assert saved.meta["saved_from"] == "contacts2" and saved.meta["added_sources"] == 3
        client.activate("contacts-saved")
        assert _mapped_from(client, "contacts-saved") == mapped2 and len(mapped2) > len(added | {"src"})

        # the bundle carries them, and an import serves them
        bundle = client.export_checkpoint("contacts")
        assert set(SUPPORT_FILES) <= set(VersionStore.read_bundle(bundle))
        client.import_checkpoint(bundle, "contacts-copy")
        client.activate("contacts-copy")
        assert _mapped_from(client, "contacts-copy") == added | {"src"}

        client.activate("v1")  # rollback: the weights and the contacts of v1
        assert _mapped_from(client, "v1") == {"src"}
    finally:
        client.activate("v1")
        for name in ("contacts", "contacts2", "contacts-saved", "contacts-copy"):
            try:
                client.delete_checkpoint(name)
            except Exception:  # noqa: BLE001 - a failed step above may not have made it
                pass


def test_adapt_refuses_part_labelled_sources_and_stores_nothing(client, cloud):
    obs = observation("syn-pliers", seed=3)
    vv, uu = np.nonzero(obs.mask)
    labelled = explicit_source(obs.rgb, obs.depth, obs.intrinsics, obs.part_mask, (uu[0], vv[0]), (uu[-1], vv[-1]))
    a = client.propose(cloud, TASK, n_samples=4, top_k=1).actions[0]
    before = {v.name for v in client.checkpoints().versions}
    with pytest.raises(BadRequestError) as err:
        client.adapt(
            "syn-pliers",
            TASK,
            [InteractionRecord(cloud, a.p1, a.R1, a.p2, a.R2, True)],
            steps=0,
            name="labelled",
            sources=[labelled],
        )
    assert err.value.field == "sources.0.mask"
    assert {v.name for v in client.checkpoints().versions} == before
