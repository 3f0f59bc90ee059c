"""Errors of a Monte Carlo campaign: one-line :class:`~nacgen.errors.NacgenError` messages."""

from __future__ import annotations

from nacgen.errors import NacgenError


class CampaignError(NacgenError):
    """A campaign cannot run or finish (bad options, a task that cannot be built)."""


class CampaignMismatchError(CampaignError):
    """The output folder holds another campaign, or a campaign and no ``--resume``."""


class ChunkError(CampaignError):
    """A chunk result or chunk file is inconsistent with its campaign."""
