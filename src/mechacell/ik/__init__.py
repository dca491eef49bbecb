"""Learned inverse kinematics: data sets (this module needs only numpy); the models and
the search import torch and optuna where they are used."""

from .base import IKModel
from .dataset import IKDataset, load_dataset, make_dataset

__all__ = ["IKModel", "IKDataset", "make_dataset", "load_dataset"]
