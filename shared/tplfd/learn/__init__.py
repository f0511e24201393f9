"""tplfd.learn"""
