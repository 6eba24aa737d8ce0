"""dexmani_warp.hands"""
