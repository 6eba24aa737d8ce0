"""dexmani_warp.rl"""
