"""Deprecated: ready-made scenarios. A study is now a study file (:mod:`uvms_osc.studies`);
``uvms_osc.studies.scenario(uvms_osc.studies.load(NAME), model)`` replaces these."""

from .eelume_study import Scenario, eelume_study, gsta_laws, pd_laws, study_tasks

__all__ = ["Scenario", "eelume_study", "pd_laws", "gsta_laws", "study_tasks"]
