"""dynmodel.render"""
