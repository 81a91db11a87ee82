from decoupled import paper


def test_paper_tables_are_the_shipped_copy():
    t = paper.tables()
    assert set(t) == {"table2_lead_2r", "table3_lead_3r", "section3_lqr_3r",
                      "table4_uncertainty", "table5_friction",
                      "twisting_torque_deviation"}
    assert len(t["table2_lead_2r"]["rows"]) == 9
    assert paper.parameters()["lead"]["gain_crossover_rad_s"] == 89.44
