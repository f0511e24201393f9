"""tplfd.record"""
