"""dexmani_warp.prior"""
