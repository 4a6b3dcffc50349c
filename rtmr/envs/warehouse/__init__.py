"""Warehouse: shelves, aisles and robots doing their own tasks (paper, Section 6.1)."""

from rtmr.envs.warehouse.env import Warehouse, WarehouseConfig, WarehouseParams, WarehouseState
from rtmr.envs.warehouse.robots import Robots

__all__ = ["Robots", "Warehouse", "WarehouseConfig", "WarehouseParams", "WarehouseState"]
