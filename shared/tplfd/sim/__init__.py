"""tplfd.sim"""
