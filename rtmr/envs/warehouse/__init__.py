"""Warehouse: shelves, aisles and robots doing their own tasks (paper, Section 6.1)."""

from rtmr.envs.warehouse.env import Warehouse, WarehouseParams, WarehouseState
from rtmr.envs.warehouse.robots import Robots

__all__ = ["Robots", "Warehouse", "WarehouseParams", "WarehouseState"]
