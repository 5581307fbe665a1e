"""Controllers the world loop runs: pure RL, and RGB with a synchronous or an asynchronous (threaded) planner."""
from rgb_warp.controllers.asynchronous import AsyncRGB
from rgb_warp.controllers.rgb import RGBController, RGBStats
from rgb_warp.controllers.rl import RLController
from rgb_warp.controllers.sync import SyncRGB

__all__ = ["AsyncRGB", "RGBController", "RGBStats", "RLController", "SyncRGB"]
